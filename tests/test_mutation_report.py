"""The mutation command's own logic (tests/mutation/run.py), without running mutmut: its --only check and
the report's table, survivors and equivalent mutants."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

RUN = Path(__file__).resolve().parent / "mutation" / "run.py"
_spec = importlib.util.spec_from_file_location("mutation_run", RUN)
mutation = sys.modules["mutation_run"] = importlib.util.module_from_spec(_spec)  # dataclasses look it up
_spec.loader.exec_module(mutation)


def test_only_takes_the_configured_modules_and_packages():
    allowed = mutation.configured_paths()
    assert "cosim/compare.py" in allowed and "cosim/identification/" in allowed
    assert mutation.mutant_glob("cosim/compare.py", allowed) == "cosim.compare.*"
    assert mutation.mutant_glob("cosim/identification/", allowed) == "cosim.identification.*"
    assert mutation.mutant_glob("cosim/identification/recursive.py", allowed) == "cosim.identification.recursive.*"


def test_a_module_that_is_not_mutated_is_one_line_and_exit_code_2():
    done = subprocess.run([sys.executable, str(RUN), "--only", "cosim/compar.py"], capture_output=True, text=True)
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr == ("tests/mutation/run.py: --only: 'cosim/compar.py' is not a mutated module (did you mean "
                           "'cosim/compare.py'?); the modules are set by only_mutate in pyproject.toml\n")
    jobs = subprocess.run([sys.executable, str(RUN), "--jobs", "0"], capture_output=True, text=True)
    assert jobs.returncode == 2 and jobs.stderr == "tests/mutation/run.py: --jobs: must be at least 1, not 0\n"


def test_the_report_scores_without_the_equivalent_and_lists_every_mutant():
    module = mutation.Module("cosim/x.py", killed=[f"k{i}" for i in range(17)],
                             survived={"s1": "survived: `a - b`", "s2": "no tests: `None`", "s3": "survived: `0`"},
                             equivalent={"e1": "the clip can never act"})
    pending = mutation.Module("cosim/y.py", unchecked=4)
    text = mutation.report([module, pending], ["`e9` in equivalent.toml is no mutant of this run"], 125.0, 1)
    assert "| `cosim/x.py` | 17 / 20 | 85.0 % | 1 | yes |" in text and "took 2.1 min" in text
    assert "`cosim/y.py` (4 mutants unchecked)" in text and "cosim/y.py` |" not in text
    assert "- `s2`: no tests: `None`" in text and "- `e1`: the clip can never act" in text
    assert "## Problems with equivalent.toml" in text
    module.killed.pop()
    assert "| 16 / 19 | 84.2 % | 1 | **no** |" in mutation.report([module], [], None, 2)
