# A confidence ellipse of landing points in the site's ENU frame.

float64 sigma            # 1, 2, 3: the ellipse of that Mahalanobis radius
float64 probability      # the 2-D probability it contains, 1 - exp(-sigma^2/2)
float64 semi_major_m
float64 semi_minor_m
float64 azimuth_deg      # the major axis's azimuth: deg clockwise from north, [0, 180)
