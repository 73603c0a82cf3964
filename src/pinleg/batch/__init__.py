"""Many trials at once: ``pinleg batch`` on Dask (dask.distributed), from the cores of one machine to a cluster.

A jobs file holds one pinleg command a line (``solve --markers trial.c3d --map ... --out trial.mot``), input
paths relative to the jobs file, output paths relative to the batch's output folder. Each job runs the command
line's own code in a Dask worker and writes the files it writes alone, byte for byte, each whole; the batch
writes ``summary.csv`` (one row a job, with checksums that ``resume`` checks). :func:`run` is the entry point;
docs/batch.md the reference.
"""

from .jobs import Job, JobsFile, job_commands, read_jobs
from .plan import Plan, make_plan
from .runner import BatchResult, run
from .summary import Row, read_summary
from .worker import JobResult

__all__ = ["run", "BatchResult", "read_jobs", "Job", "JobsFile", "job_commands", "make_plan", "Plan", "Row",
           "read_summary", "JobResult"]
