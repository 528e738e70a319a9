"""The fault-injection suite's harness: a bad command line, a damaged file or a killed run is one *case*, and its
outcome is one of four kinds, tallied over the session and printed at its end (``pytest_terminal_summary`` in
conftest; written as JSON to ``$CUBESTUDY_FAULTS_JSON`` where that is set):

- ``clear error``: exit status 2 (bad input) or 3 (not converged, diverged) with one line on stderr, starting
  ``cubestudy COMMAND: error:``, that names what was wrong, and no traceback;
- ``handled``: the run goes on and does the right thing with the fault, and says so (a damaged cache entry
  recomputed, an outlier flagged and kept out of the means, a left-over partial file removed);
- ``traceback``: an exception escaped to the user;
- ``silent result``: the run ended as if nothing were wrong (exit 0 with a wrong or incomplete result).

A test asserts its case's expected kind, so a regression fails the suite; the tally is the figure of the
closing note (cases, clear errors, handled, tracebacks, silent results)."""

from __future__ import annotations

import contextlib
import io
import traceback
from dataclasses import dataclass

CLEAR_ERROR, HANDLED, TRACEBACK, SILENT = "clear error", "handled", "traceback", "silent result"
KINDS = (CLEAR_ERROR, HANDLED, TRACEBACK, SILENT)

TALLY: list[dict] = []
"""Every case classified this session: {'group', 'case', 'kind'}."""


@dataclass
class Outcome:
    """What one command line did: its exit status, its stderr and stdout, and the traceback of an escaped
    exception (None where none escaped)."""

    status: int
    err: str
    out: str
    traceback: str | None


def run_cli(argv: list[str]) -> Outcome:
    """``cubestudy argv`` in this process, stdout and stderr captured, an escaped exception caught.

    argparse's own errors (``SystemExit(2)``) count as the exit status they give."""
    from compare.cli import main

    out, err = io.StringIO(), io.StringIO()
    status, escaped = 0, None
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            status = main(list(argv))
        except SystemExit as e:
            status = e.code if isinstance(e.code, int) else 2
        except Exception:  # noqa: BLE001 - an escaped exception is exactly what this harness counts
            status, escaped = 1, traceback.format_exc()
    return Outcome(status, err.getvalue(), out.getvalue(), escaped)


def error_line(outcome: Outcome) -> str:
    """The last stderr line (argparse prints its usage first, then the error line)."""
    lines = outcome.err.strip().splitlines()
    return lines[-1] if lines else ""


def kind_of(outcome: Outcome, words: tuple[str, ...] = ()) -> str:
    """The kind of an outcome where an error was expected: a clear error when the status is 2 or 3 and the
    error line starts ``cubestudy`` and contains every one of ``words``."""
    if outcome.traceback is not None:
        return TRACEBACK
    line = error_line(outcome)
    if outcome.status in (2, 3) and line.startswith("cubestudy") and "error:" in line and all(w in line for w in words):
        return CLEAR_ERROR
    return SILENT if outcome.status == 0 else TRACEBACK


def record(group: str, case: str, kind: str) -> str:
    """Add a case to the session's tally; returns ``kind``."""
    assert kind in KINDS, kind
    TALLY.append({"group": group, "case": case, "kind": kind})
    return kind


def expect_clear_error(group: str, argv: list[str], words: tuple[str, ...] = (), status: int = 2) -> Outcome:
    """Run ``argv``, tally it, and assert a clear error with exit ``status`` naming every one of ``words``."""
    outcome = run_cli(argv)
    kind = record(group, " ".join(argv), kind_of(outcome, words))
    assert kind == CLEAR_ERROR and outcome.status == status, (
        f"{argv}: expected a clear error (exit {status}) naming {words}; got {kind}, exit {outcome.status}\n"
        f"stderr: {outcome.err}\n{outcome.traceback or ''}")
    return outcome


def counts() -> dict:
    """The tally: cases, and the count of each kind, overall and per group."""
    def tally(rows):
        return {"cases": len(rows), **{k: sum(r["kind"] == k for r in rows) for k in KINDS}}
    groups = sorted({r["group"] for r in TALLY})
    return {**tally(TALLY), "groups": {g: tally([r for r in TALLY if r["group"] == g]) for g in groups}}
