"""The ROS-free core both paths share: geometry, alignment, scoring, the session, teams, TF
rules, results, the course, the cloud type; imports only the base modules (errors, atomic,
formats, the C++ modules)."""
