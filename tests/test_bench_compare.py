"""benchmarks/compare.py: the side-by-side table of two checkouts (medians and ratios), and its refusal of a folder
that is not a pinleg checkout."""

from __future__ import annotations

import pytest
from benchmarks import compare


def test_the_table_gives_medians_and_ratios():
    runs = {("before", "many:lmdls"): [{"wall": 2e-6, "cpu": 1e-6}, {"wall": 4e-6, "cpu": 1e-6},
                                       {"wall": 3e-6, "cpu": 9e-6}],
            ("after", "many:lmdls"): [{"wall": 1.5e-6, "cpu": 2e-6}] * 3,
            ("before", "path:ccd"): [{"wall": 1e-5, "cpu": 1e-5}], ("after", "path:ccd"): [{"wall": 2e-5, "cpu": 1e-5}]}
    lines = compare.table(runs, {}).splitlines()
    assert lines[2] == "| many:lmdls (per target) | 3 µs | 1.5 µs | 0.500 | 1 µs | 2 µs | 2.000 |"
    assert lines[3] == "| path:ccd (the whole path) | 5.01 ms | 10 ms | 2.000 | 5.01 ms | 5.01 ms | 1.000 |"


def test_a_folder_that_is_no_checkout_is_refused(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_:
        compare.main([str(tmp_path)])
    assert exit_.value.code == 2 and "BEFORE must be a pinleg checkout" in capsys.readouterr().err
