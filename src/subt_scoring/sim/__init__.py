"""Simulated runs for tests and the demo; imports every layer but cli; the bags are written
with the package's own ROS 1 bag writer (bags.ros1_writer) and messages
(bags.ros1_messages): no ROS, the camera bags' images and lz4 chunks included.

Every run writes its bag and text files through `subt_scoring.sim.bagwriting`.

`subt_scoring.sim.run` writes the deterministic sample run: a SubT-Tunnel-like bag
(`chinook`, SR course, configuration B) with drifting wheel odometry in TF, its coded
artifacts file, a faults variant and a truth file to compute expected scores from.
The CLI is `scripts/make_sample_run`.
"""
