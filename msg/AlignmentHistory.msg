# Every step the frame aligner has taken so far, oldest first, published latched
# after each step so a late subscriber still sees the alignment valid at any stamp.
Header header
uint32 observations_total         # fiducial observations in the coded-artifacts file
FiducialAlignment[] steps
