"""Many independent targets at once: ``solve_many`` on random reachable targets and on a grid, with throughput.

``sample_workspace`` draws joint angles uniformly inside the limits (the paper's eq. 2, seeded) and gives their
toe positions: targets that are reachable by construction. ``solve_many`` solves each from the same start (no
warm start: unlike ``solve_trajectory``, the order does not matter). A grid over the workspace's bounding box
mixes reachable and unreachable targets; the unreachable ones come back with success False and the closest
posture, so the share solved maps the workspace. Throughput depends on the machine and its load.

Run: python many_targets.py [N]   (N random targets, default 2000)
"""

import sys

import numpy as np

import pinleg

n = int(sys.argv[1]) if len(sys.argv) > 1 else 2000
leg = pinleg.Leg.from_urdf()
targets = pinleg.sample_workspace(leg, n, seed=1).points  # (n, 2) m in R0, all reachable
print(f"{n} random reachable targets (seed 1)")
print(f"{'method':<12}{'solved':>8}{'max error (m)':>15}{'targets/s':>12}")
for method in ("analytical", "mppi", "lmdls"):
    r = pinleg.solve_many(leg, targets, method=method)
    print(f"{method:<12}{r.success.mean():8.1%}{r.error.max():15.1e}{n / r.time_s:12,.0f}")

ws = pinleg.sample_workspace(leg, 20000, seed=2).points
x = np.linspace(ws[:, 0].min(), ws[:, 0].max(), 25)
y = np.linspace(ws[:, 1].min(), ws[:, 1].max(), 25)
grid = np.stack(np.meshgrid(x, y, indexing="ij"), axis=-1).reshape(-1, 2)
r = pinleg.solve_many(leg, grid, method="lmdls")
print(f"\ngrid of {len(grid)} targets over x {x[0]:.2f}..{x[-1]:.2f} m, y {y[0]:.2f}..{y[-1]:.2f} m: "
      f"{r.success.mean():.0%} reachable, {len(grid) / r.time_s:,.0f} targets/s")
far = np.flatnonzero(~r.success)[0]
print(f"an unreachable one, {grid[far].round(3)} m: error {r.error[far]:.3f} m, reason: {r.reasons[far]}")
