"""``python -m benchmarks [--quick] [--only a,b] [--docs] [--json FILE]`` from the repository root."""

from __future__ import annotations

import argparse
import json
import sys
import time

from pinleg.io.atomic import write_atomic

from . import registry, report
from .runner import load_average, machine


def _parser(names: list[str]) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m benchmarks",
                                description="pinleg's IK methods against rtb's ik_LM and pink; prints Markdown.")
    p.add_argument("--quick", action="store_true", help="a short run: smaller sizes, fewer repeats")
    p.add_argument("--only", metavar="A,B", help=f"run these cases only (of: {', '.join(names)})")
    p.add_argument("--docs", action="store_true",
                   help="write the tables into docs/benchmarks.md (a full run of every case only)")
    p.add_argument("--json", metavar="FILE", help="also write the raw numbers as JSON")
    return p


def _selected(cases: list[registry.Case], only: str | None) -> list[registry.Case]:
    if not only:
        return cases
    wanted = [w.strip() for w in only.split(",")]
    unknown = sorted(set(wanted) - {c.name for c in cases})
    if unknown:
        raise SystemExit(f"python -m benchmarks: unknown case(s) {', '.join(unknown)}; "
                         f"known: {', '.join(c.name for c in cases)}")
    return [c for c in cases if c.name in wanted]


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    cases = registry.load()
    args = _parser([c.name for c in cases]).parse_args(argv)
    if args.docs and (args.quick or args.only):
        raise SystemExit("python -m benchmarks: --docs publishes a full run of every case (no --quick, --only)")
    ctx = registry.Context(registry.QUICK if args.quick else registry.FULL)
    info, t0 = machine(), time.perf_counter()
    sections = []
    for c in _selected(cases, args.only):
        ctx.log(f"{c.name} ...")
        sections.append(c.run(ctx))
    info["load average at end"] = load_average()
    text = report.render(info, " ".join(["python -m benchmarks", *argv]), sections, time.perf_counter() - t0)
    print(text)
    if args.docs:
        print(f"wrote {report.write_docs(text)}")
    if args.json:
        write_atomic(args.json, json.dumps({"machine": info, "sections": {s.title: s.data for s in sections}},
                                           indent=1, default=float))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
