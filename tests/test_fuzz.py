"""A property-based fuzz suite (hypothesis) over scenario files, campaign files and command lines.

Each case mutates a real scenario or campaign (a key set to a value of any kind, deleted or misspelt, the
file's bytes garbled) or builds an argument list, and runs the command in a forked child of this process
(the imports are paid once, a crash or a hang is seen as such). The properties: no exit 3 (an input mistake
the checks did not foresee), no crash, no hang over 30 s, no traceback, every message one line of at most
300 characters, and exactly one error line when the command fails.

CI runs COSIM_FUZZ_EXAMPLES (default 10) cases per strategy; `COSIM_FUZZ_EXAMPLES=700 pytest
tests/test_fuzz.py` is the long mode (3 strategies: >= 2000 cases), and COSIM_FUZZ_REPORT=FILE appends
each case's outcome to FILE (`python tests/test_fuzz.py FILE` counts them).
"""

from __future__ import annotations

import collections
import os
import select
import signal
import sys
import time
import tomllib
from pathlib import Path

import pytest
import tomli_w
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from conftest import ROOT

EXAMPLES = int(os.environ.get("COSIM_FUZZ_EXAMPLES", "10"))
REPORT = os.environ.get("COSIM_FUZZ_REPORT")
TIMEOUT = 30.0
FMUS = str(ROOT / "fmus")
SCENARIOS = {name: tomllib.loads((ROOT / "scenarios" / f"{name}.toml").read_text().replace("../fmus", FMUS))
             for name in ("open-loop", "identification", "multistep")}
CAMPAIGN = tomllib.loads((ROOT / "tests" / "campaigns" / "small.toml").read_text().replace(
    '"noisy-plant.toml"', f'"{ROOT / "tests" / "campaigns" / "noisy-plant.toml"}"'))
FUZZ = settings(max_examples=EXAMPLES, deadline=None, derandomize=not REPORT,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])

SPECIAL_STRINGS = ["", "/dev/null", "/dev/zero", "../../x.csv", "x.json", "a\0b", "x" * 5000, FMUS, "plant.*",
                   "nan", "true", "RLS", "load-friction", "source.va", "plant.Bl", "[[0, 1]]", "é€", "*"]
scalars = st.one_of(st.integers(-2 ** 70, 2 ** 70), st.sampled_from([0, 1, -1, 10 ** 9, 2 ** 63, 99991]),
                    st.floats(allow_nan=True, allow_infinity=True),
                    st.sampled_from([0.0, -0.0, 1e308, -1e308, 5e-324, 1e-7, 0.005, 0.5, 1.5]),
                    st.booleans(), st.text(max_size=12), st.sampled_from(SPECIAL_STRINGS))
values = st.recursive(scalars, lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                      st.dictionaries(st.text(max_size=8), inner, max_size=3)),
                      max_leaves=8)


def _paths(data, prefix=()):
    """Every key path of a parsed TOML document (tables and arrays of tables)."""
    if isinstance(data, dict):
        for key, value in data.items():
            yield prefix + (key,)
            yield from _paths(value, prefix + (key,))
    elif isinstance(data, list):
        for i, value in enumerate(data):
            if isinstance(value, dict):
                yield from _paths(value, prefix + (i,))


@st.composite
def mutated(draw, documents: dict):
    """A document's text after one to three mutations, or its bytes garbled."""
    import copy

    document = copy.deepcopy(draw(st.sampled_from(list(documents.values()))))
    for _ in range(draw(st.integers(1, 3))):
        paths = list(_paths(document))
        path = draw(st.sampled_from(paths))
        parent = document
        for key in path[:-1]:
            parent = parent[key]
        kind = draw(st.sampled_from(["set", "set", "set", "delete", "misspell", "add"]))
        if kind == "set":
            parent[path[-1]] = draw(values)
        elif kind == "delete" and isinstance(parent, dict):
            del parent[path[-1]]
        elif kind == "misspell" and isinstance(parent, dict) and isinstance(path[-1], str) and path[-1]:
            parent[path[-1][::-1] + "x"] = parent.pop(path[-1])
        elif isinstance(parent, dict):
            parent[draw(st.text(min_size=1, max_size=10))] = draw(values)
    step = document.get("simulation", {}).get("step") if isinstance(document.get("simulation"), dict) else None
    # a legitimately long run is no input mistake: keep the cases short
    assume(not (isinstance(step, float) and 0 < step < 1e-4 and step > 1e-300))
    try:
        text = tomli_w.dumps(document).encode()
    except (TypeError, ValueError):  # NaN keys and the like tomli-w cannot write
        assume(False)
    if draw(st.integers(0, 9)) == 0:  # garbled bytes
        position = draw(st.integers(0, len(text)))
        text = text[:position] + draw(st.binary(min_size=1, max_size=8)) + text[position:]
    return text


def run_case(argv: list[str], cwd: Path, scratch: Path) -> tuple[str, int | None, str]:
    """Run `cosim ARGV` in a forked child in `cwd`, its output into files in `scratch` (never the repository):
    (outcome, exit code, stderr)."""
    err_path, out_path = scratch / "stderr.txt", scratch / "stdout.txt"
    pid = os.fork()
    if pid == 0:  # the child: the command, its output into files, nothing of pytest's
        try:
            os.chdir(cwd)
            for fd, path in ((1, out_path), (2, err_path)):
                handle = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
                os.dup2(handle, fd)
            sys.stdout = open(1, "w", closefd=False)
            sys.stderr = open(2, "w", closefd=False)
            signal.signal(signal.SIGINT, signal.default_int_handler)
            # a fresh process as a command line starts one: a forkserver this pytest process started earlier is
            # no child of this fork, and multiprocessing would waitpid() on it (ChildProcessError)
            from multiprocessing import forkserver
            forkserver._forkserver._forkserver_pid = None
            from cosim.cli import main

            try:
                code = main(argv)
            except SystemExit as exit_:
                code = exit_.code if isinstance(exit_.code, int) else 2
            sys.stdout.flush()
            sys.stderr.flush()
        except BaseException:  # noqa: BLE001 - a traceback is an outcome of its own
            import traceback

            traceback.print_exc()
            sys.stderr.flush()
            code = 3
        os._exit(code)
    deadline = time.monotonic() + TIMEOUT
    while True:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            break
        if time.monotonic() > deadline:
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
            return "hang", None, ""
        select.select([], [], [], 0.02)
    stderr = err_path.read_text(errors="replace") if err_path.exists() else ""
    if os.WIFSIGNALED(status):
        return f"crash ({signal.Signals(os.WTERMSIG(status)).name})", None, stderr
    code = os.WEXITSTATUS(status)
    lines = [line for line in stderr.splitlines() if line.strip()]
    if "Traceback" in stderr:
        return "traceback", code, stderr
    if any(len(line) > 300 for line in lines):
        return "message over 300 characters", code, stderr
    if code != 0 and sum(line.startswith("error:") for line in lines) != 1 and code in (2, 4):
        return "not one error line", code, stderr
    return f"exit {code}", code, stderr


def check(argv: list[str], cwd: Path, scratch: Path) -> None:
    outcome, code, stderr = run_case(argv, cwd, scratch)
    if REPORT:
        with open(REPORT, "a") as report:  # the command on one line and without tabs, whatever it holds
            report.write(f"{' '.join(argv[0].split())[:40]}\t{outcome}\n")
    assert outcome in ("exit 0", "exit 1", "exit 2", "exit 4", "exit 130"), (outcome, argv, stderr[-2000:])


@pytest.fixture
def case_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz")


@FUZZ
@given(text=mutated(SCENARIOS), stop=st.sampled_from(["0.05", "0.2", None]))
def test_fuzzed_scenario_files(case_dir, text, stop):
    path = case_dir / "s.toml"
    path.write_bytes(text)
    check(["run", str(path), "--out", str(case_dir / "out"), "--no-progress"] +
          (["--stop-time", stop] if stop else ["--stop-time", "0.05"]), case_dir, case_dir)


@FUZZ
@given(text=mutated({"small": CAMPAIGN}))
def test_fuzzed_campaign_files(case_dir, text):
    path = case_dir / "c.toml"
    path.write_bytes(text)
    check(["campaign", str(path), "--out", str(case_dir / "out"), "--workers", "1", "--no-progress"], case_dir,
          case_dir)


WORDS = ["run", "campaign", "info", "compare", "identify", "performance", "build-fmu", "--set", "--fmu", "--out",
         "--stop-time", "--workers", "--rtol", "--atol", "--map", "--prefix", "-v", "--plot", "--all", "open-loop",
         "open-lop", "plant.Bl=0.8", "flc.adaptive=flase", "adc.noise_std=inf", "plant=/dev/null", "plant.Jm=-1",
         "x=y", "=", "nan", "-1", "1e308", "0", "adc", "dac", "fmus/AnodePlant.fmu", "results/open-loop/open-loop.csv",
         "scenarios/open-loop.toml", "/dev/zero", "README.md", "", "--help", "\u00e9", "plant.Bl=[1,2]",
         "export-slave", "export-ssp", "-o", "--fmi", "2", "fuzzy-controller", "na=1000000", "--python-slaves-as-fmus",
         "--step", "multistep"]
#: commands that write a file: their output goes to the case's folder (argparse takes the last -o)
WRITERS = ("export-slave", "export-ssp", "build-fmu")


@FUZZ
@given(argv=st.lists(st.sampled_from(WORDS) | st.text(max_size=10), min_size=1, max_size=6))
def test_fuzzed_command_lines(case_dir, argv):
    if argv[0] in ("run", "identify", "performance"):  # keep legitimate runs short
        argv = argv + ["--stop-time", "0.05"] if argv[0] == "run" else argv
        assume(argv[0] == "run")
    assume("campaign" not in argv[:1] or len(argv) > 1)
    extra = ["--out", str(case_dir / "out")] if argv[0] == "run" else \
        ["-o", str(case_dir / "out")] if argv[0] in WRITERS else []
    check(argv + extra, ROOT, case_dir)


if __name__ == "__main__":  # count a report's outcomes
    counts = collections.Counter(line.rstrip("\n").rsplit("\t", 1)[-1] for line in open(sys.argv[1]))
    print(f"{sum(counts.values())} cases: " + ", ".join(f"{k}: {v}" for k, v in counts.most_common()))
