"""Write tests/slow_tests.txt from the durations of a whole run of the suite on an empty kernel folder:

    WMRDYN_KERNEL_DIR=$(mktemp -d) python -m pytest --durations=0 -q > durations.txt
    python tests/make_slow_list.py durations.txt

Every test (its parameters dropped) one of whose phases took at least ``--seconds`` (default 0.5 s) is
listed: on a cold kernel folder those are the tests that compile a kernel or start fresh processes. A
test that only becomes slow once another leaves the quick loop (it compiles a kernel it used to find
compiled) is found by running the quick loop on an empty kernel folder and adding what it reports.
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

HEADER = """# Tests left out of the quick loop (python -m pytest -m "not slow"): they compile kernels or run whole
# pipelines in fresh processes. Made by tests/make_slow_list.py from a whole run's durations; one node id
# (without parameters) a line.
"""


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("durations", type=Path, help="the output of a run with --durations=0")
    parser.add_argument("--seconds", type=float, default=0.5, help="the threshold [s] (default 0.5)")
    parser.add_argument("--keep", action="store_true", help="add to the present list instead of replacing it")
    args = parser.parse_args(argv)
    slow = set()
    for line in args.durations.read_text(encoding="utf-8").splitlines():
        m = re.match(r"\s*([0-9.]+)s (call|setup|teardown)\s+(\S+)", line)
        if m and float(m.group(1)) >= args.seconds:
            slow.add(m.group(3).split("[", 1)[0])
    out = Path(__file__).with_name("slow_tests.txt")
    if args.keep and out.exists():
        slow |= {ln.strip() for ln in out.read_text(encoding="utf-8").splitlines() if ln.strip() and not ln.startswith("#")}
    out.write_text(HEADER + "".join(f"{name}\n" for name in sorted(slow)), encoding="utf-8")
    print(f"{len(slow)} tests in {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
