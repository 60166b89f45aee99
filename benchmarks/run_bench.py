"""The solver comparison behind docs/performance.md ("Solver comparison"): a thin script around
``treeik bench`` that runs from a source checkout without installing the console script.

    pip install -e '.[bench]'
    python benchmarks/run_bench.py                 # the full run: 20 seeds, ~20 min on 2 cores
    python benchmarks/run_bench.py --quick         # a smoke run: 4 small scenarios, 2 seeds, seconds

Any ``treeik bench`` option is accepted (``--seeds``, ``--solvers``, ``--only``, ``--max-seconds``,
``--out``, ``--plot``, ``--raw``); see ``treeik bench --help``. The scenarios and budgets are defined in
python/treeik/bench/suite.py.
"""

from __future__ import annotations

import sys

from treeik.cli import main

if __name__ == "__main__":
    sys.exit(main(["bench", *sys.argv[1:]]))
