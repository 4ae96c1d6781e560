"""Mutation testing of the numerical core and the master (issue 17): run mutmut, write the score per module.

    python tests/mutation/run.py [--only cosim/compare.py ...] [--jobs N] [--report results/mutation/report.md]

mutmut 3 (configured in pyproject.toml, [tool.mutmut]) copies cosim/ into mutants/, mutates the configured
modules, maps every selected test to the functions it calls (its stats run, cached in mutants/) and runs each
mutant against the tests of its function only. This script adds what mutmut lacks: a report per module that
keeps equivalent mutants apart, read from tests/mutation/equivalent.toml (a mutant name, the mutated line as
`mutmut show` prints it after its "+", and a one-line reason). An entry whose line no longer matches the mutant
(mutmut numbers the mutants of a function in order, so an edit renumbers them) is reported as stale and counted
as not equivalent. Not part of the test suite: pytest collects no file here.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
EQUIVALENT = Path(__file__).resolve().parent / "equivalent.toml"
REPORT = ROOT / "results" / "mutation" / "report.md"
TARGET = 85.0  # per cent of the non-equivalent mutants killed, in each module (issue 17)
KILLED = {"killed", "timeout", "caught by type check"}  # mutmut's own count of the killed


@dataclass
class Module:
    """One mutated file's outcome: its killed, surviving and equivalent mutants (name -> mutated line)."""

    path: str
    killed: list[str] = field(default_factory=list)
    survived: dict[str, str] = field(default_factory=dict)  # name -> the status and mutated line
    equivalent: dict[str, str] = field(default_factory=dict)  # name -> reason
    unchecked: int = 0

    @property
    def score(self) -> float:
        tried = len(self.killed) + len(self.survived)
        return 100.0 * len(self.killed) / tried if tried else 100.0


def fail(message: str) -> None:
    """Bad input: one line, exit code 2, no traceback."""
    print(f"tests/mutation/run.py: {message}", file=sys.stderr)
    raise SystemExit(2)


def configured_paths() -> list[str]:
    """The only_mutate patterns of [tool.mutmut], as the paths --only accepts."""
    patterns = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["mutmut"]["only_mutate"]
    return [p.removesuffix("*") for p in patterns]


def mutant_glob(path: str, allowed: list[str]) -> str:
    """mutmut's name pattern for the mutants of a file (cosim/compare.py) or package (cosim/control/)."""
    from cosim.errors import did_you_mean

    inside = [a for a in allowed if path == a or (a.endswith("/") and path.startswith(a) and path.endswith(".py"))]
    if not inside or not (ROOT / path).exists():
        fail(f"--only: {path!r} is not a mutated module{did_you_mean(path, allowed)}; "
             f"the modules are set by only_mutate in pyproject.toml")
    return path.removesuffix(".py").rstrip("/").replace("/", ".") + ".*"


def run_mutmut(patterns: list[str], jobs: int) -> tuple[int, float]:
    """mutmut run on the patterns (all configured modules when empty); its exit code and wall time."""
    started = time.monotonic()
    done = subprocess.run([sys.executable, "-m", "mutmut", "run", "--max-children", str(jobs), *patterns],
                          cwd=ROOT)
    return done.returncode, time.monotonic() - started


def mutated_line(name: str, path: Path) -> str:
    """The line a mutant puts in place of the original, as `mutmut show` prints it (after its "+")."""
    from mutmut.mutation.diff_apply import get_diff_for_mutant

    diff = get_diff_for_mutant(name, path=path).splitlines()
    added = [line[1:].strip() for line in diff if line.startswith("+") and not line.startswith("+++")]
    return " / ".join(added) if added else "(line removed)"


def load_equivalent() -> dict[str, dict[str, str]]:
    """The hand-written equivalent mutants: name -> {line, reason}."""
    entries = tomllib.loads(EQUIVALENT.read_text()) if EQUIVALENT.exists() else {}
    for name, entry in entries.items():
        missing = {"line", "reason"} - set(entry)
        if missing:
            fail(f"{EQUIVALENT.relative_to(ROOT)}: {name}: missing {', '.join(sorted(missing))}")
    return entries


def collect(equivalent: dict[str, dict[str, str]]) -> tuple[list[Module], list[str]]:
    """Every mutated module's outcome from mutmut's result files, and the problems with equivalent.toml."""
    from mutmut.mutation.data import SourceFileMutationData
    from mutmut.stats import status_by_exit_code
    from mutmut.utils.file_utils import walk_mutatable_files

    modules, problems, seen = [], [], set()
    for path in sorted(walk_mutatable_files()):
        data = SourceFileMutationData(path=path)
        data.load()
        if not data.exit_code_by_key:
            continue
        module = Module(str(path))
        for name, code in sorted(data.exit_code_by_key.items(), key=lambda item: natural(item[0])):
            status = status_by_exit_code[code]
            listed = equivalent.get(name)
            seen.add(name)
            if code is None:
                module.unchecked += 1
            elif status in KILLED:
                module.killed.append(name)
                if listed:
                    problems.append(f"`{name}` is listed as equivalent but a test kills it")
            else:
                line = mutated_line(name, path)
                if listed and listed["line"].strip() == line:
                    module.equivalent[name] = listed["reason"]
                else:
                    if listed:
                        problems.append(f"`{name}` is stale in equivalent.toml: it now makes `{line}`, "
                                        f"not `{listed['line']}`")
                    module.survived[name] = f"{status}: `{line}`"
        modules.append(module)
    problems += [f"`{name}` in equivalent.toml is no mutant of this run" for name in equivalent if name not in seen]
    return modules, problems


def natural(name: str) -> tuple[str, int]:
    """cosim.compare.x_compare__mutmut_10 after ..._9."""
    stem, _, number = name.rpartition("__mutmut_")
    return stem, int(number) if number.isdigit() else 0


def report(modules: list[Module], problems: list[str], seconds: float | None, jobs: int) -> str:
    """The markdown report: the table per module, then the surviving and the equivalent mutants."""
    import mutmut

    complete = [m for m in modules if not m.unchecked]
    lines = ["# Mutation testing: the score per module", "",
             f"Written by `python tests/mutation/run.py` (mutmut {mutmut.__version__}, "
             f"{jobs} child process{'es' if jobs > 1 else ''}). A module passes when at least {TARGET:g} % of its "
             "non-equivalent mutants are killed; equivalent mutants (tests/mutation/equivalent.toml) are listed "
             "with their reason below, not counted.", ""]
    if seconds is not None:
        lines += [f"The last mutmut run took {seconds / 60:.1f} min wall time.", ""]
    lines += ["| module | killed / non-equivalent | score | equivalent | passes |", "| --- | --- | --- | --- | --- |"]
    for m in complete:
        tried = len(m.killed) + len(m.survived)
        lines.append(f"| `{m.path}` | {len(m.killed)} / {tried} | {m.score:.1f} % | {len(m.equivalent)} | "
                     f"{'yes' if m.score >= TARGET else '**no**'} |")
    pending = [m for m in modules if m.unchecked]
    if pending:
        lines += ["", "Not (completely) run, so left out of the table: "
                  + ", ".join(f"`{m.path}` ({m.unchecked} mutants unchecked)" for m in pending) + "."]
    if problems:
        lines += ["", "## Problems with equivalent.toml", ""] + [f"- {p}" for p in problems]
    lines += ["", "## Surviving mutants", ""]
    survivors = [(name, what) for m in complete for name, what in m.survived.items()]
    lines += [f"- `{name}`: {what}" for name, what in survivors] or ["None."]
    lines += ["", "## Equivalent mutants", ""]
    equivalents = [(name, why) for m in complete for name, why in m.equivalent.items()]
    lines += [f"- `{name}`: {why}" for name, why in equivalents] or ["None."]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", nargs="+", default=[], metavar="PATH",
                        help="mutate only these modules or packages (default: every configured one)")
    parser.add_argument("--jobs", type=int, default=1, help="mutmut child processes (the machine is shared)")
    parser.add_argument("--report", type=Path, default=REPORT, help="the markdown report to write")
    parser.add_argument("--report-only", action="store_true", help="write the report from the last run")
    arguments = parser.parse_args(argv)
    if arguments.jobs < 1:
        fail(f"--jobs: must be at least 1, not {arguments.jobs}")
    os.chdir(ROOT)  # mutmut reads pyproject.toml and writes mutants/ in the working directory
    sys.path.insert(0, str(ROOT))
    allowed = configured_paths()
    patterns = [mutant_glob(path, allowed) for path in arguments.only]
    equivalent = load_equivalent()
    code, seconds = (0, None) if arguments.report_only else run_mutmut(patterns, arguments.jobs)
    if code != 0:
        print(f"tests/mutation/run.py: mutmut run failed (exit code {code}); no report written", file=sys.stderr)
        return code
    modules, problems = collect(equivalent)
    arguments.report.parent.mkdir(parents=True, exist_ok=True)
    arguments.report.write_text(report(modules, problems, seconds, arguments.jobs))
    print(f"wrote {arguments.report}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
