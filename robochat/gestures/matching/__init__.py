"""Runtime stage 2: ICP matching of a prepared drawing against a reference (paper IV-C to IV-E).

``icp`` (the entry point), ``candidates`` (the windows tried), ``general`` (the reference
implementation), ``fast`` (the batched numpy one), ``_kernels`` with ``_refine_kernels`` (the
numba one) and ``jit`` (compiling it in the background; recognition never waits for the compiler).

The three implementations run the same named stages (each in its own arithmetic: batched
arrays, complex numbers, or compiled scalar loops)::

    stage                       general._Loop        fast                 _kernels, _refine_kernels
    initial pose (i <-> i)      initial_pose         _initial_poses       _initial_poses
    prune                       candidates.survivors candidates.survivors _prune
    correspond (IV-B, IV-C)     correspond           _correspond          _correspond
    rotate and scale (IV-D/E)   similarity_step,     _rotate_scale        _rotate_scale
                                paper_step
    converge                    iterate              (fixed iterations)   _similarity
    stretch (bounded affine)    -                    _stretch             _stretch
    score (IV-E, shape terms)   scores               _iv_e, _shape_terms  _score, _shape_terms

May import: the runtime modules at the top of :mod:`robochat.gestures`, :mod:`.prepare` and
:mod:`robochat.errors`; never ``training``, ``sim``, ``data`` or ``evaluation``.
"""
