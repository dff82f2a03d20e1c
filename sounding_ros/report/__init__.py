"""Results out: figures, the HTML report, GeoJSON/KML/CSV exports."""
