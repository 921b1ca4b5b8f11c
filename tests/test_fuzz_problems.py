"""Fuzzing the problem-file door: random and mutated TOML documents never give a traceback.

Every document either loads (a valid problem) or raises ProblemError with a one-line message
naming the file; through the CLI a bad document ends with exit code 2, one line on stderr and
no output directory (nor a leftover temporary one). Valid documents are not run here (a mutated
t_final can make a run long); the bundled problems are run by tests/test_cli.py.
"""

import math
import string
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from armocp.cli import main
from armocp.problems import SCHEMA, Problem, ProblemError, load_problem

PROBLEMS = sorted((Path(__file__).resolve().parent.parent / "problems").glob("*.toml"))
TEXTS = [p.read_text() for p in PROBLEMS]

KEYS = sorted({k for table in SCHEMA.values() for k in table} | {"kind", "preset", "junk", "Length", "modes"})
TABLES = sorted(SCHEMA) + ["paramters", "extra"]
WORDS = ["simulate", "rest_to_rest", "minimum_time", "campbell", "paper", "none", "cycloidal", "tabulated",
         "constant", "radau", "legendre", "free", "prescribed", "worst", "sum", "derived", "zv", "zvd", "cvodes", ""]


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v == math.inf else "-inf" if v == -math.inf else repr(v))
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return "{" + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + "}"


scalars = st.one_of(st.booleans(), st.integers(-10**6, 10**6), st.floats(allow_nan=True, allow_infinity=True),
                    st.sampled_from(WORDS), st.text(string.printable, max_size=8))
values = st.one_of(scalars, st.lists(st.one_of(st.integers(-3, 12), st.floats(-1e3, 1e3), st.sampled_from(WORDS)),
                                     max_size=4),
                   st.dictionaries(st.sampled_from(["q1", "theta", "jerk", "effort", "x"]), st.floats(-1, 1), max_size=2))
documents = st.dictionaries(st.sampled_from(TABLES), st.dictionaries(st.sampled_from(KEYS), values, max_size=5),
                            max_size=6)


def _render(doc: dict) -> str:
    return "".join(f"[{t}]\n" + "".join(f"{k} = {_toml_value(v)}\n" for k, v in body.items()) for t, body in doc.items())


@st.composite
def mutated(draw):
    """A bundled file with a few random edits: delete, duplicate or replace a span, insert junk."""
    text = draw(st.sampled_from(TEXTS))
    for _ in range(draw(st.integers(1, 4))):
        i = draw(st.integers(0, len(text)))
        j = min(len(text), i + draw(st.integers(0, 12)))
        op = draw(st.sampled_from(["delete", "insert", "replace", "duplicate", "number"]))
        junk = draw(st.text(string.printable, max_size=6))
        if op == "delete":
            text = text[:i] + text[j:]
        elif op == "insert":
            text = text[:i] + junk + text[i:]
        elif op == "replace":
            text = text[:i] + junk + text[j:]
        elif op == "duplicate":
            text = text[:j] + text[i:j] + text[j:]
        else:                                   # swap a number for another one
            text = text[:i] + draw(st.sampled_from(["-1", "0", "1e300", "nan", "-inf", "0.5", "7", "1e-30"])) + text[j:]
    return text


def _check(text: str) -> None:
    with tempfile.TemporaryDirectory() as d:
        f = Path(d) / "fuzz.toml"
        f.write_text(text, encoding="utf-8", errors="surrogatepass")
        try:
            problem = load_problem(f)
        except ProblemError as err:
            msg = str(err)
            assert msg.startswith(str(f)) and "\n" not in msg.strip(), msg
            out = Path(d) / "out"
            import contextlib
            import io
            stderr = io.StringIO()
            with contextlib.redirect_stderr(stderr), contextlib.redirect_stdout(io.StringIO()):
                code = main(["run", str(f), "--out", str(out)])
            assert code == 2
            lines = stderr.getvalue().strip().splitlines()
            assert len(lines) == 1 and lines[0].startswith("armocp: error: ") and "Traceback" not in lines[0]
            assert not out.exists() and not list(Path(d).glob(".out.*"))
        else:
            assert isinstance(problem, Problem)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(documents)
def test_random_documents(doc):
    _check(_render(doc))


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mutated())
def test_mutated_bundled_files(text):
    _check(text)


@settings(max_examples=100, deadline=None)
@given(st.text(max_size=200))
def test_arbitrary_text(text):
    _check(text)


@pytest.mark.parametrize("text", ["\x00\x01", "[a]\n[a]\n", "a = 1\n", "[problem]\ntask = 3\n", "[ocp]\n"])
def test_edge_documents(text):
    _check(text)
