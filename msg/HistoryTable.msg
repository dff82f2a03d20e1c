# One table of a flight's time history: columns of equal length, each named with its
# unit ("time_s", "altitude_m", "dynamic_pressure_pa"), stored row by row. SI units,
# positions in the launch site's ENU frame, times since ignition.

string name            # "rail", "ascent", "distance", "sonde_track", "motor_track",
                       # "weighting" (Figure 4: one row per wind layer)
string[] columns       # the numeric columns
uint32 rows
float64[] values       # rows x len(columns), row after row (NaN: no value)
string[] labels        # the text column "phase" of each row, when the table has one
                       # (empty otherwise)
