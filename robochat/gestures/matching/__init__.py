"""Runtime stage 2: ICP matching of a prepared drawing against a reference (paper IV-C to IV-E).

``icp`` (the entry point), ``candidates`` (the windows tried), ``general`` (the reference
implementation), ``fast`` (the batched numpy one), ``_kernels`` (the numba one) and ``jit``
(compiling it in the background; recognition never waits for the compiler).

May import: the runtime modules at the top of :mod:`robochat.gestures`, :mod:`.prepare` and
:mod:`robochat.errors`; never ``training``, ``sim``, ``data`` or ``evaluation``.
"""
