# A survey loop around a field, read from a GeoJSON file: the route, the points and where it lies on the Earth.
name: geo-route
description: >-
  Greedy Knockdown + robust LP and constant speed on the headland route of a field of about 490 m x 365 m
  (specs/examples/data/field.geojson, WGS 84), 1360 m around, with the 8 points of interest of the file's
  Point features (two with their own V); a 30 m x 17.32 m camera footprint, v_max = 15 m/s and an
  acceleration limit of 4 m/s^2, so every schedule is flown as a trajectory.
notes:
  - "Export for a flight controller: `sensorsched run specs/examples/geo-route.yaml --out out/geo` then
    `sensorsched export out/geo` writes, per schedule, a QGroundControl mission (mission.plan) and the
    route, points and speeds as GeoJSON (route.geojson) besides the CSV files."
  - "The file holds two routes (the headland route and the field boundary); `feature` picks one. The local
    plane's origin is the route's first vertex (the south-west corner); `origin: {lat, lon}` would move it."
  - "Values the paper leaves open use the project defaults (docs/paper-notes): rate 1 Hz, initial
    covariance diag(V)."
seed: 13
trials: 3
scenario:
  path: {type: geojson, file: data/field.geojson, feature: headland-route}
  footprint: {type: camera-rectangle, along: 30.0, across: 17.32}
  points: {from_path: true}
  process: {type: wiener, low: 0.0, high: 1.0}
  sensor: {rate: 1.0, V: 10.0}
  vehicle: {v_min: 0.5, v_max: 15.0, a_max: 4.0}
schedulers:
  - {type: knockdown, segments: 272}
  - {type: constant, segments: 272}
objectives: [spectral-radius]
evaluation:
  method: simulate
  duration: 1200.0
  window: 400.0
  initial_positions: [0.0, 10.0, 20.0]
executor: processes
