"""The live run without ROS: what the nodes decide while a bag plays (live scoring, lockstep,
TF delivery, recording, SLAM input, run watch); imports the base modules, core, bags,
offline and maps."""
