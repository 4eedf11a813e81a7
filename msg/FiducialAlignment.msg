# The frame aligner's state after it processed one fiducial observation (one
# fiducial line of the coded-artifacts file, in stamp order).
#
# header.stamp: the observation's stamp. This alignment is the one in force for every
#               report stamped at or after it, until the next step's stamp.
# header.frame_id: the darpa (surveyed) frame.
Header header
string map_frame                  # the SLAM frame the transform maps from
uint32 step                       # 1-based index of the observation in stamp order
string observation                # label of the observation, e.g. fiducial_4
bool observation_used             # false if it could not be placed in the map frame
string observation_reason         # why not, empty if used
bool valid                        # true once >= 3 distinct fiducials are aligned
string reason                     # why not valid, empty if valid
string[] fiducials                # fiducials in the fit (latest sighting of each)
float64[] residuals               # |T p_map - p_darpa| per fiducial, metres, same order
string model                      # full | flat (initialize_flat) | yaw (yaw_only)
float64 rms_residual              # metres
float64[] leave_one_out           # per fiducial in `fiducials`: its distance under the fit of
                                  # the others (NaN with fewer than 4), metres
string[] rejected                 # fiducials dropped as outliers (~reject_outliers)
float64[] rejected_residuals      # their distance under the fit, metres
float64 collinearity              # sigma2/sigma1 of the fitted map points (0: on a line)
float64 planarity                 # sigma3/sigma1 (0: in a plane)
geometry_msgs/Transform transform # T_darpa_map: maps map-frame points into darpa
