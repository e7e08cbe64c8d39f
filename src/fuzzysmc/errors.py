"""Exceptions of fuzzysmc.

Every exception derives from :class:`FuzzySMCError` and from the built-in it refines, so
callers may catch either. Messages are one line and name the offending item:

* :class:`InputError` (a ``ValueError``): a bad argument of a function or constructor, named
  as ``argument 'x0'`` or ``DesignOptions.polish_fraction``;
  :class:`DimensionError` is one with the expected and actual shapes;
  :class:`ConfigError` is one raised by the config layer only, naming the file and the key
  (the config layer turns the library's :class:`InputError` into it);
* :class:`ModelError`: a fuzzy model that cannot be evaluated where asked;
* :class:`SolverUnavailableError`, :class:`SimulationError` (no C compiler),
  :class:`OutputError` (an output folder that cannot be used);
* :class:`DesignError`: a baseline design that cannot be computed at all;
* :class:`UncertifiedDesignError`: the policy refusing an uncertified design;
* :class:`MachineError`: the machine cannot do what was asked (disk full, an unusable cache
  folder, a C compiler that fails on every input); the message says what to do.

An LMI verdict (infeasible, uncertified) and a simulation's outcome (diverged) are data of the
results (``verdict``, ``status``, ``message``), not exceptions. The CLI maps exceptions to exit
codes in one place: 1 for :class:`UncertifiedDesignError`, 2 for every other error.

Messages speak of the library's arguments, never of command-line flags. An argument the caller
may change to get past an error is named as it is passed, ``allow_uncertified=True``,
``resume=True``, ``solver="scs"``, and a folder argument as "another out folder"; the CLI prints
each as its flag (``--allow-uncertified``, ``--solver scs``, "another --out") from its one table
of flags, as it prints the argument an error is about (:attr:`InputError.name`,
:attr:`OutputError.argument`).
"""

from __future__ import annotations

__all__ = [
    "FuzzySMCError",
    "InputError",
    "ConfigError",
    "DimensionError",
    "ModelError",
    "SolverUnavailableError",
    "DesignError",
    "SimulationError",
    "UncertifiedDesignError",
    "OutputError",
    "MachineError",
    "machine_error",
    "one_line",
]


#: an error message is one line of at most this many characters (values in it are excerpted)
MAX_MESSAGE = 300


def one_line(text: str, width: int = MAX_MESSAGE) -> str:
    """``text`` on one line, cut to ``width`` characters (a long value echoed in a message)."""
    text = " ".join(str(text).split())
    return text if len(text) <= width else text[: width - 4] + " ..."


class FuzzySMCError(Exception):
    """Base class of every error raised by fuzzysmc (messages are one line)."""

    def __init__(self, *args):
        super().__init__(*(one_line(a) if isinstance(a, str) else a for a in args))


class InputError(FuzzySMCError, ValueError):
    """A value given to a fuzzysmc function or constructor is not valid.

    Parameters
    ----------
    message : str
        What is wrong and what is expected.
    name : str, optional
        The argument or option, e.g. ``"x0"`` or ``"polish_fraction"``; a dotted path inside
        a structured argument (``"equations.dx2"``).
    owner : str, optional
        The class whose option ``name`` is (``"DesignOptions"``); the config layer maps it to
        the config section of the same options.
    file : str, optional
        A file the value was read from (a saved design).
    """

    def __init__(self, message: str, *, name: str | None = None, owner: str | None = None,
                 file: str | None = None):
        self.name = name if name is None else one_line(str(name), 120)
        self.owner = owner
        self.file = file
        self.detail = one_line(message)
        super().__init__(self._compose())

    def prefixed(self, text: str) -> InputError:
        """A copy of this error whose detail starts with ``text`` (where it happened, e.g.
        "at the sweep point a = 2, b = 0: ")."""
        import copy

        new = copy.copy(self)
        new.detail = one_line(f"{text}{self.detail}")
        new.args = (new._compose(),)
        return new

    def _where(self) -> str:
        if not self.name:
            return ""
        if self.owner:
            return f"{self.owner}.{self.name}"
        return f"{'entry' if self.file else 'argument'} '{self.name}'"

    def _compose(self) -> str:
        where = [w for w in (str(self.file) if self.file else "", self._where()) if w]
        prefix = ": ".join(where)
        return f"{prefix}: {self.detail}" if prefix else self.detail


class DimensionError(InputError):
    """An array has the wrong shape; the message names it, expected and actual shape."""


class ConfigError(InputError):
    """A configuration file or mapping is malformed or inconsistent (raised by the config
    layer only, which turns the :class:`InputError` of the library into this, naming the file
    and the key).

    Parameters
    ----------
    message : str
        What is wrong and what is expected.
    file : str, optional
        The file the value came from.
    key : str, optional
        Dotted key of the offending value, e.g. ``model.rules[1].A``.
    """

    def __init__(self, message: str, *, file: str | None = None, key: str | None = None):
        super().__init__(message, name=key, file=file)

    @property
    def key(self) -> str | None:
        """The dotted config key."""
        return self.name

    def _where(self) -> str:
        return f"key '{self.name}'" if self.name else ""

    def with_file(self, file: str) -> ConfigError:
        """Return a copy of this error that names ``file``."""
        return ConfigError(self.detail, file=file, key=self.key)


class ModelError(FuzzySMCError, ValueError):
    """A fuzzy model cannot be evaluated, e.g. every rule weight is zero at a state."""


class SolverUnavailableError(FuzzySMCError, ImportError):
    """A requested LMI solver is not installed; the message names the pip package."""


class DesignError(FuzzySMCError, RuntimeError):
    """A design could not be computed at all (a baseline whose Riccati equation has no
    stabilising solution); an LMI verdict (infeasible, uncertified) is data, not an error."""


class SimulationError(FuzzySMCError, RuntimeError):
    """A simulation could not be set up (divergence is reported as a status, not raised)."""


class UncertifiedDesignError(FuzzySMCError, RuntimeError):
    """A design that is not certified was given where a certified one is required.

    Raised by :func:`fuzzysmc.sim.smc_controller` (and the commands built on it) unless
    ``allow_uncertified=True``; the CLI exits with code 1 and the one-line reason, with the
    argument that lets it through (:attr:`argument`) named as its flag.
    """

    def __init__(self, message: str, *, argument: str = "allow_uncertified"):
        self.argument = argument
        super().__init__(message)


class OutputError(FuzzySMCError, ValueError):
    """An output path cannot be used as asked (a file, below a file, not writable, another
    program's folder, a file fuzzysmc would have to replace); the CLI exits with code 2.

    Parameters
    ----------
    message : str
        What is wrong and what to do.
    argument : str
        The argument the error is about (``"out"``, the output folder; ``"resume"``); the CLI
        names its flag.
    """

    def __init__(self, message: str, *, argument: str = "out"):
        self.argument = argument
        self.detail = one_line(message)
        super().__init__(f"{argument}: {message}")


class MachineError(FuzzySMCError, OSError):
    """The machine cannot do what was asked, whatever the input: the disk is full, the kernel
    cache folder cannot be used, the C compiler fails on a trivial program. Not a bug of
    fuzzysmc and not bad input; the message says what to do. The CLI prints it as
    ``environment: ...`` and exits with code 2."""

    def __init__(self, message: str):
        self.detail = one_line(message)
        super().__init__(self.detail)


def machine_error(exc: OSError, what: str) -> FuzzySMCError:
    """The error to raise for an ``OSError`` met while doing ``what`` (e.g. "write out/x.npz"):
    a full disk or quota is a :class:`MachineError` with what to do, anything else an
    :class:`OutputError`."""
    import errno

    why = exc.strerror or str(exc)
    if exc.errno in (errno.ENOSPC, errno.EDQUOT):
        return MachineError(f"cannot {what}: {why}; free some space (or choose a folder on "
                            "another disk) and run the command again")
    return OutputError(f"cannot {what} ({why})", argument="output")
