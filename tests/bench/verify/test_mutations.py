"""bench/verify/mutations.py: every mutant's text is found exactly once in the tree (a
refactoring that changes a planted bug's text would otherwise make it STALE silently), and
``--only`` takes numbers and ranges and refuses anything else in one line."""

import importlib.util
import subprocess
import sys

import pytest

from repo_paths import REPO

_spec = importlib.util.spec_from_file_location("mutations", REPO / "bench" / "verify" / "mutations.py")
mutations = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(mutations)


@pytest.mark.parametrize("mutant", mutations.MUTANTS, ids=[m.name for m in mutations.MUTANTS])
def test_every_mutant_applies_once(mutant):
    text = (REPO / mutant.path).read_text()
    assert text.count(mutant.old) == 1
    assert mutant.new != mutant.old


def test_only_takes_numbers_and_ranges():
    assert mutations._numbers("3,7", 52) == {3, 7}
    assert mutations._numbers("29-31, 1", 52) == {29, 30, 31, 1}
    for bad in ("45-x", "0", "53", "5-3", "", "1,,2", "-4"):
        assert mutations._numbers(bad, 52) is None, bad


def test_a_bad_only_is_one_line_and_status_2():
    r = subprocess.run([sys.executable, str(REPO / "bench" / "verify" / "mutations.py"), "--only",
                        "45-x"], capture_output=True, text=True)
    n = len(mutations.MUTANTS)
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr == (f"mutations: --only must be mutant numbers 1..{n} such as 3,7 or 29-50, "
                        f"not '45-x'\n")
