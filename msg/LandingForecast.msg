# Where each body would land under the planned sequence, flown from the flight
# tracker's state (issue 28; sounding_ros.tracking.landing.forecast_landings; docs/
# tracking.md section 10). Published latched on tracking/landing_forecast at most every
# landing_period_s. header.stamp is the state's time, header.frame_id "launcher_enu".

std_msgs/Header header
float64 liftoff_stamp_s             # the lift-off epoch the times count from, POSIX s
float64 time_since_liftoff_s        # the tracked state the forecast was flown from
string reason                       # how it was had (whole mission, canopy, held)
float64 compute_s                   # its cost on the tracker's worker
float64 elevation_deg               # the launcher setting of the plan it follows
float64 azimuth_deg
string plan_source                  # launch solution (its stamp) or the parameters
BodyLandingForecast[] bodies
