"""What a dive keeps from one program to the next: the parameters and the macros.

A :class:`DiveState` is immutable; the :class:`~robochat.interpreter.session.Session` owns the
current one and replaces it, in one assignment, when a program ends (as far as the program got:
see ``Session._commit``). A program that is refused (it breaks the envelope, the e-stop is
latched, another program runs) never gets that far, so it leaves nothing behind. Everyone else
(the live composer, say) reads the session's state; nobody keeps a copy.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

from robochat.language.nodes import MacroDef
from robochat.language.profile import Profile

__all__ = ["DiveState"]


@dataclass(frozen=True)
class DiveState:
    """Parameters (name -> value) and macros (number -> definition), read-only."""

    params: Mapping[str, float]
    macros: Mapping[int, MacroDef]

    def __post_init__(self) -> None:
        # Copies behind read-only views: a caller's dict changing later cannot change the state.
        object.__setattr__(self, "params", MappingProxyType(dict(self.params)))
        object.__setattr__(self, "macros", MappingProxyType(dict(self.macros)))

    @classmethod
    def initial(cls, profile: Profile) -> DiveState:
        """The state of a new dive: the profile's default parameters, no macros."""
        return cls(profile.defaults(), {})

    def replace(
        self, *, params: Mapping[str, float] | None = None, macros: Mapping[int, MacroDef] | None = None
    ) -> DiveState:
        return DiveState(self.params if params is None else params, self.macros if macros is None else macros)
