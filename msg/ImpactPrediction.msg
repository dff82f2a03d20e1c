# The instantaneous impact point (IIP) of the tracked vehicle at one update of the
# flight tracker (issue 28): where it would come down if its thrust stopped now, with
# drag in the wind (the project's 6-DoF fall, sounding_ros.tracking.iip.drag_iip, carried
# to this update: docs/tracking.md section 9), and beside it the vacuum IIP (the Kepler
# conic, tracking.iip.vacuum_iip). header.stamp is the measurement's time, header.frame_id
# "launcher_enu". Latitudes/longitudes are WGS-84 (deg); east/north are metres in the
# launcher's ENU frame (its tangent plane). Unknown values are NaN.

std_msgs/Header header

float64 liftoff_stamp_s          # the lift-off epoch the times below count from, POSIX s
float64 time_since_liftoff_s     # the estimate's time
string update_source             # the measurement of this update: gnss, velocity
string update_outcome            # accepted, initialised (tracking/filter.py Outcome)

# the IIP with drag
string status                    # ok, no_impact, below_surface, failed
string reason                    # why not ok (or why it is the vacuum IIP, or that the
                                 # fall is of a predicted burnout state)
string method                    # drag_carried: the last fall with drag, carried by the
                                 # vacuum IIP's change since its state (docs/tracking.md
                                 # section 9); before the first fall the vacuum IIP's
                                 # (vacuum_kepler...)
float64 latitude_deg
float64 longitude_deg
float64 east_m
float64 north_m
float64 range_m                  # from the launcher along the ground
float64 impact_time_since_liftoff_s
float64 time_to_impact_s
float64 drag_fall_age_s          # this update's time minus the time of the estimate
                                 # behind the fall (of a predicted burnout state:
                                 # the estimate it was predicted from)
# its 1-sigma ellipse: the state covariance through the vacuum IIP's Jacobian (an
# approximation for the IIP with drag, docs/tracking.md section 5) plus the fall model's
# spread (16 falls of the uncertainty model's draws: tracking/fall_spread.py) plus the
# carry's own error (carry_sigma_m on both axes)
float64 sigma_major_m
float64 sigma_minor_m
float64 major_azimuth_deg        # of the major axis, clockwise from north, [0, 180)
float64 fall_spread_age_s        # this update's time minus the spread's state's (NaN: no
                                 # spread yet: the ellipse is the state's alone)
float64[4] covariance_en_m2      # east/north at the IIP, row-major
float64 carry_sigma_m            # the carry's own error, 1 sigma: the drag's share of the
                                 # fall times the vacuum IIP's change it was carried by
                                 # (docs/tracking.md section 9)
# how fast it moves over the ground (east/north at the IIP): the Jacobian times the
# acceleration the IIP does not fall with (the thrust for the IIP with drag)
float64 ground_velocity_east_mps
float64 ground_velocity_north_mps
float64 ground_speed_mps

# the vacuum IIP (the Kepler conic; with the first-order J2 correction on WGS-84)
string vacuum_status
string vacuum_reason
float64 vacuum_latitude_deg
float64 vacuum_longitude_deg
float64 vacuum_east_m
float64 vacuum_north_m
float64 vacuum_range_m
float64 vacuum_time_to_impact_s
float64 vacuum_ground_velocity_east_mps    # the Jacobian times thrust + drag
float64 vacuum_ground_velocity_north_mps

# the filter's state: site-ENU position (m), Earth-relative velocity (m/s), covariance
float64[3] position_enu_m
float64[3] velocity_enu_mps
float64[36] state_covariance     # 6x6 row-major: m^2, m^2/s, m^2/s^2
