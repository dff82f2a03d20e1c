# GeoJSON data for annotating maps: the one-field foxglove_msgs/msg/GeoJSON of Foxglove's
# schemas (https://docs.foxglove.dev/docs/visualization/message-schemas/geo-json/), the
# type Foxglove's Map panel draws. Written here from that page because no
# ros-jazzy-foxglove-msgs wheel exists; the field and type name are Foxglove's, so the
# wire type and its hash are those of the real package.

# GeoJSON data encoded as a UTF-8 string
string geojson
