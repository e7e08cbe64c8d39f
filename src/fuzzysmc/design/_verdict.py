"""What a design proves: the :class:`Verdict` of an LMI design, and the one policy for designs
that are not certified (:func:`require_certified`)."""

from __future__ import annotations

import enum

from ..errors import UncertifiedDesignError

__all__ = ["Verdict", "DESIGN_VERDICTS", "require_certified"]


class Verdict(enum.StrEnum):
    """The verdict of the LMI design behind a controller.

    A :class:`enum.StrEnum`: each member is its JSON word (``"certified"``...), so files keep
    their format and ``str(Verdict.CERTIFIED) == "certified"``.
    """

    #: the independent NumPy certificate passed (``docs/theory.md`` section 4)
    CERTIFIED = "certified"
    #: the solver proved infeasibility, or the margin is clearly negative
    INFEASIBLE = "infeasible"
    #: a point was returned but the certificate did not pass
    UNCERTIFIED = "uncertified"
    #: no LMI design stands behind the controller (LQR, gains given by hand)
    NONE = "none"

    @property
    def certified(self) -> bool:
        """True only for :attr:`CERTIFIED`."""
        return self is Verdict.CERTIFIED

    @property
    def failed(self) -> bool:
        """True when an LMI design stands behind the controller and did not certify it."""
        return self in (Verdict.UNCERTIFIED, Verdict.INFEASIBLE)


#: the verdicts a design result (design.json) may carry
DESIGN_VERDICTS = (Verdict.CERTIFIED, Verdict.INFEASIBLE, Verdict.UNCERTIFIED)


def require_certified(design, *, allow_uncertified: bool = False, what: str = "design") -> None:
    """The one policy for uncertified designs: raise unless certified or explicitly allowed.

    Parameters
    ----------
    design : DesignResult
    allow_uncertified : bool
        Accept a design that is not certified (its outputs are then marked uncertified).
    what : str
        What the design is called in the message.

    Raises
    ------
    UncertifiedDesignError
        With the design's one-line reason and the argument that lets it through
        (``allow_uncertified=True``; the CLI names its flag).
    """
    if design.certified or allow_uncertified:
        return
    reason = design.message or f"verdict {design.verdict}"
    raise UncertifiedDesignError(
        f"refused: the {what} is {design.verdict} ({reason.split(': ', 1)[-1]}); pass "
        "allow_uncertified=True to run it anyway, marked uncertified",
        argument="allow_uncertified")
