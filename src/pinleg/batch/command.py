"""What ``pinleg batch`` does once its arguments are parsed: run the batch, say where its summary is and what
failed; exit 0 every job ok, 1 some failed (2 for a bad jobs file: a :class:`~pinleg.errors.JobsError`)."""

from __future__ import annotations


def run_batch(args) -> int:
    from .runner import run

    result = run(args.jobs, args.out, scheduler=args.scheduler, workers=args.workers, resume=args.resume,
                 progress=not args.quiet)
    ok = [row for row in result.rows if row.status == "ok"]
    failed = [row for row in result.rows if row.status != "ok"]
    print(f"wrote {result.summary}: {len(ok)} ok, {len(failed)} failed"
          f"{f', {len(result.skipped)} complete already (skipped)' if result.skipped else ''}")
    for row in failed:
        print(f"failed: {row.job.strip()}: {row.error}")
    return result.status
