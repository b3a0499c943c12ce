# The row's trellis as measured once per block (prunebot.formats.row_description.RowDescription).
# The planner puts these wires and posts in its collision scene (`prunebot plan --row FILE`;
# `--no-trellis` leaves them out): a 2.5 mm wire is nearly invisible to a depth camera.
# These values are the simulator's trellis (config/sim.yaml, vine.trellis).
# Row frame: origin on the ground on the row line, y along the row, z up, x across the row
# (lateral offset; the robot works from -x). Lengths in metres. Unknown keys are errors.
version: 1

row:                     # the row's extent along its line (row frame y)
  start_m: -6.0
  end_m: 6.0

wires:                   # each runs the whole row
  - name: cordon         # the cordon arms are trained along it
    height_m: 0.95       # above the ground
    lateral_m: 0.0
    diameter_m: 0.0025   # 2.5 mm high-tensile wire
  - name: catch_1_near   # catch wires: pairs 0.12 m apart, the canes between them
    height_m: 1.25
    lateral_m: -0.06
    diameter_m: 0.0025
  - name: catch_1_far
    height_m: 1.25
    lateral_m: 0.06
    diameter_m: 0.0025
  - name: catch_2_near
    height_m: 1.55
    lateral_m: -0.06
    diameter_m: 0.0025
  - name: catch_2_far
    height_m: 1.55
    lateral_m: 0.06
    diameter_m: 0.0025

posts:
  spacing_m: 5.5         # posts every 5-6 m
  first_m: -3.7          # the first post from the row's start, along the row
  width_m: 0.075         # square timber
  height_m: 1.8          # above the ground
  lateral_m: 0.0

# The vines' trunks, surveyed once like the posts: each a vertical cylinder from the ground that
# holds the trunk, its lean included, up to where it turns into the cordon arms. None here: the
# simulator grows each vine's trunk from its seed, and the demo describes that trunk itself.
# trunks:
#   - {along_m: 0.0, lateral_m: 0.0, diameter_m: 0.12, height_m: 0.9}
