"""What an export wrote and what its C function takes: the record, the checks on a name and a directory, C text.

:class:`ExportedC` is the record :func:`~armocp.export.export_torque` and :func:`~armocp.export.export_controller`
return; :class:`Signal` names one of its C function's inputs or outputs with its shape and unit. The helpers
below check a C name and an output directory and write numbers as C literals that read back to the same double.
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import MappingProxyType
from typing import Any

from .._version import __version__
from ..errors import InvalidArgument

__all__ = ["ExportedC", "Signal"]

#: C99's keywords (a name may be none of them)
C_KEYWORDS = frozenset(
    "auto break case char const continue default do double else enum extern float for goto if inline int long "
    "register restrict return short signed sizeof static struct switch typedef union unsigned void volatile while "
    "_Bool _Complex _Imaginary".split())

#: the longest name: the generated symbols add up to 20 characters to it, and C99 guarantees 31 significant
#: characters of an external name only, which every compiler in use exceeds; 40 keeps the symbols readable
MAX_NAME = 40


@dataclasses.dataclass(frozen=True)
class Signal:
    """One input or output of an exported C function.

    Attributes
    ----------
    name : str
        The C parameter's name.
    shape : tuple of int
        () for a scalar (a ``double`` by value, or a ``double *`` for an output), (n,) for an array of n doubles.
    unit : str
        SI unit of every entry (``"various"``: see ``description``).
    description : str
        What it is, for a person.
    """

    name: str
    shape: tuple[int, ...]
    unit: str
    description: str


@dataclasses.dataclass(frozen=True)
class ExportedC:
    """What an export wrote: a C source and its header, the function a caller calls, its inputs and outputs.

    Attributes
    ----------
    name : str
        The export's C name (the prefix of every symbol it defines; the header's macros use it in capitals).
    kind : str
        ``"torque"``, ``"tracking_controller"`` or ``"pd_controller"``.
    directory : Path
        Where the files are.
    header, source : Path
        The ``.h`` and the ``.c`` file.
    function : str
        The C function a caller calls (``name`` for a torque, ``name_step`` for a controller).
    signature : str
        Its C prototype, as the header declares it.
    inputs, outputs : tuple of Signal
        Its inputs and outputs in the order of the prototype (outputs through pointers, after the inputs).
    constants : mapping of str to float
        The figures the header defines as macros (sample time [s], time span [s], sizes), by macro name.
    casadi_function : casadi.Function or None
        The CasADi function whose generated code the source holds (a controller's step); None for a torque,
        whose C is written out directly.
    prototypes : tuple of str
        Every function the header declares (``signature`` first).
    """

    name: str
    kind: str
    directory: Path
    header: Path
    source: Path
    function: str
    signature: str
    inputs: tuple[Signal, ...]
    outputs: tuple[Signal, ...]
    constants: Mapping[str, float] = dataclasses.field(default_factory=lambda: MappingProxyType({}))
    casadi_function: Any = None
    prototypes: tuple[str, ...] = ()

    @property
    def paths(self) -> tuple[Path, Path]:
        """(header, source)."""
        return self.header, self.source


def check_name(name: Any) -> str:
    """``name`` if it is a C identifier that is no C keyword, at most :data:`MAX_NAME` characters, else
    InvalidArgument."""
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name) or name in C_KEYWORDS \
            or len(name) > MAX_NAME or name.startswith("__") or re.match(r"_[A-Z]", name) or \
            name.lower().startswith("casadi_"):
        raise InvalidArgument(f"name={name!r} is not a usable C name; allowed: a C identifier (letters, digits and "
                              f"underscores, not starting with a digit) of at most {MAX_NAME} characters that is "
                              "no C keyword, does not start with '__', '_' and a capital or 'casadi_', e.g. "
                              "'armocp_torque'")
    return name


def prepare_directory(directory: Any, files: Sequence[str], *, force: bool) -> Path:
    """The output directory, created if missing; an existing one must be empty unless ``force`` (then only
    ``files`` in it are replaced, nothing else is touched)."""
    if not isinstance(force, bool):
        raise InvalidArgument(f"force={force!r} is not a bool; allowed: True, False")
    if not isinstance(directory, (str, Path)) or not str(directory).strip():
        raise InvalidArgument(f"directory={directory!r} is not a path; allowed: a directory to write the C files "
                              "into (created if missing)")
    out = Path(directory)
    if out.exists() and not out.is_dir():
        raise InvalidArgument(f"directory={str(out)!r} exists and is not a directory; allowed: a directory that does "
                              "not exist or is empty (or force=True)")
    if out.is_dir() and any(out.iterdir()) and not force:
        held = sorted(p.name for p in out.iterdir())
        shown = ", ".join(held[:5]) + (", ..." if len(held) > 5 else "")
        raise InvalidArgument(f"directory={str(out)!r} holds files ({shown}); allowed: a directory that does not "
                              f"exist or is empty, or force=True (which replaces {', '.join(files)} and leaves the "
                              "rest)")
    out.mkdir(parents=True, exist_ok=True)
    return out


def c_double(value: float) -> str:
    """A finite double as a C literal that reads back to the same double (Python's shortest round-trip repr)."""
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{value!r} is not finite")
    text = repr(value)
    return text if any(ch in text for ch in ".en") else text + ".0"


def c_array(values: Sequence[float], per_line: int = 4, indent: str = "    ") -> str:
    """The values as the lines of a C initialiser, ``per_line`` to a line."""
    items = [c_double(v) for v in values]
    return ",\n".join(indent + ", ".join(items[i:i + per_line]) for i in range(0, len(items), per_line))


def comment_block(lines: Sequence[str]) -> str:
    """Lines as one C block comment (``*/`` inside a line is broken up)."""
    body = "\n".join((" * " + line.replace("*/", "* /")).rstrip() for line in lines)
    return f"/*\n{body}\n */\n"


def generated_by(what: str, *, casadi: bool = False) -> str:
    """The header's first line after the title: which armocp (and CasADi, for its generated code) made it from
    what."""
    import casadi as ca

    tool = f"armocp {__version__}" + (f" (CasADi {ca.__version__})" if casadi else "")
    return f"Generated by {tool} from {what}."


def signal_lines(inputs: Sequence[Signal], outputs: Sequence[Signal]) -> list[str]:
    """The inputs and outputs, one line each, for the header's comment."""
    def shape(s: Signal) -> str:
        return "scalar" if not s.shape else f"{s.shape[0]} entr{'y' if s.shape[0] == 1 else 'ies'}"

    lines = ["Inputs:"]
    lines += [f"  {s.name:<14} {shape(s):<11} [{s.unit}]  {s.description}" for s in inputs]
    lines += ["Outputs (a NULL pointer skips one):"]
    lines += [f"  {s.name:<14} {shape(s):<11} [{s.unit}]  {s.description}" for s in outputs]
    return lines


def write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` (newline "\\n" on every platform)."""
    with open(path, "w", encoding="ascii", newline="\n") as fh:
        fh.write(text)


def freeze(mapping: Mapping[str, float]) -> Mapping[str, float]:
    """A read-only copy."""
    return MappingProxyType(dict(mapping))
