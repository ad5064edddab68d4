"""Benchmark: posing a drawn arm, per scene frame (app/scene/urdf_pose.py against viser's update_cfg).

    .venv/bin/python bench/bench_pose.py [--poses 3000] [--markdown docs/bench/pose.md]

Draws each named arm in a viser server (no page connected: the messages are built and queued, as
for a page) and poses it through random configurations, every joint moving at every pose (the
dashboard's case at 1x), with `JointPoser.pose` and with `ViserUrdf.update_cfg`. Reports the CPU
time per pose; the dashboard poses each arm of each view 20 times a second.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import viser
import yourdfpy
from report import Report, markdown_option  # (bench/report.py)
from smc_lab.scene.urdf_pose import JointPoser
from viser.extras import ViserUrdf

from smc_core import robots

out = Report()


def per_pose(pose, configurations: np.ndarray) -> float:
    start = time.process_time()
    for q in configurations:
        pose(q)
    return (time.process_time() - start) / len(configurations)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--poses", type=int, default=3000)
    markdown_option(ap)
    args = ap.parse_args()
    server = viser.ViserServer(port=0, verbose=False)
    out("*Posing a drawn arm (CPU time per pose, every joint moved)*\n")
    out("| arm | moving joints | JointPoser [µs] | ViserUrdf.update_cfg [µs] |")
    out("|---|---|---|---|")
    try:
        for i, name in enumerate(robots.ROBOTS):
            _, model = robots.resolve(name)
            drawn = ViserUrdf(server, yourdfpy.URDF.load(str(model.path)), root_node_name=f"/arm{i}")
            poser = JointPoser(drawn)
            if not poser.exact:
                continue
            count = len(drawn._urdf.actuated_joint_names)
            rng = np.random.default_rng(0)
            qs = rng.uniform(-1.0, 1.0, (args.poses, count))
            ours = per_pose(poser.pose, qs)
            theirs = per_pose(drawn.update_cfg, qs[: max(1, args.poses // 10)])
            out(f"| {name} | {count} | {1e6 * ours:.0f} | {1e6 * theirs:.0f} |")
    finally:
        server.stop()
    out.save(args.markdown)


if __name__ == "__main__":
    main()
