# One flight as the trajectory simulator flew it, whole: what a report of it needs (its
# figures and event tables) without flying it again.

string flight          # what it is in the launch solution: "compensated" (the mission at
                       # the solution's setting), "uncompensated" (the no-wind setting in
                       # this wind) or "nominal_calm" (the no-wind setting in calm air)
float64 elevation_deg  # launcher setting flown
float64 azimuth_deg
string rocket_id       # the rocket flown (the simulator's rocket_id)
string wind_id         # the wind flown (its content hash; the calm flight's own)
string status          # how the flight ended: "event" (its stop event), "max_steps", ...
bool mission           # true: the whole phase model (ascent, recovery); false: the ascent
                       # to apogee only

# The phase model's own summary of the flight as JSON (sim.mission.MissionResult.summary()
# or sim.ascent.FlightResult.summary(), NaN as null) under "summary", with the rail's
# times under "rail" and the flight's events under "events" (name, time_s, altitude_m,
# east_m, north_m, body): every number the report tabulates. The typed TrajectorySummary
# of the response and the solution stays the contract; this is the report's detail.
string summary_json

HistoryTable[] tables  # "rail", "ascent" (every step, or thinned to the simulator's
                       # max_history_points), and for a mission "distance" (rocket-sonde,
                       # after separation) and each body's track ("sonde_track", ...)
