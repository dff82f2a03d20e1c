# One body's forecast landing from the flight tracker's state (issue 28;
# sounding_ros.tracking.landing.BodyLanding). Unknown values are NaN.

string body                         # sonde, motor, rocket, a spent stage's name
string status                       # ok: flown from the forecast's state; held: an
                                    # earlier state's forecast (the body is not tracked,
                                    # or the tracked state cannot be flown); no_landing;
                                    # failed
string reason                       # why not ok (held: the time it is from)
string descent_mode                 # nominal, or the failure mode the flight gives
float64 from_time_since_liftoff_s   # the tracked state it was flown from
LandingPoint landing                # time since lift-off, ENU about the launcher, WGS-84
