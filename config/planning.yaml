# Settings of the cut planner (prunebot.planning.planning_settings.PlanningSettings). SI units.
version: 1
planning:
  return_home: true              # end the plan at the start pose
  candidates:
    standoff_m: 0.12             # [m] pre-cut pose back along the approach axis
    dwell_s: 0.3                 # [s] the shear closes and opens at the cut
    approach_speed_m_s: 0.25     # [m/s] TCP speed cap on the approach and retreat lines
    waypoint_spacing_m: 0.01     # [m] line waypoints tracked by differential IK
    max_joint_step_rad: 0.2      # [rad] larger joint change between waypoints = branch jump
    roll_flip: true              # a roll-symmetric shear may cut turned by pi (a search sample)
    # The search over the cut region (prunebot/planning/region_search.py): samples of cut position
    # x approach azimuth about the cane axis x blade tilt x roll flip, cheapest first.
    region_spacing_m: 0.01       # [m] cut positions along the region's valid interval, nominal first
    region_end_margin_m: 0.005   # [m] ... kept this far inside the interval's ends (the blade's width)
    azimuth_step_deg: 15.0       # [deg] approach azimuths about the local cane axis, 0, +-15, ...
    max_azimuth_deg: 180.0       # [deg] largest azimuth from the requested approach (180: full circle)
    tilt_step_deg: 9.0           # [deg] blade tilts from square (about the cut frame's x axis)
    max_blade_tilt_deg: 18.0     # [deg] largest blade tilt from square to the cane (the validator
                                 #   allows 20: 2 deg are left for the fitted tangent's error)
    position_cost_m: 0.01        # [m] a sample this far from the nominal point costs 1
    tilt_cost_deg: 10.0          # [deg] a sample this far off square costs 1
    azimuth_cost_deg: 90.0       # [deg] a sample this far from the requested approach costs 1
    branches: 2                  # IK branches per sample
    max_candidates: 4            # candidates kept per cut (the search stops there)
    max_ik_poses: 32             # samples per cut that IK is run on (the shear fits there; seeds 0-9,
                                 #   oracle row: 126 done with 8, 128 with 32, planning time the same)
    ik_time_budget_s: 0.01       # [s] IK branch search per sample
    max_samples_checked: 4000    # samples given a verdict per cut before its search stops
    random_seed: 0
  collision:
    margin_m: 0.005              # [m] clearance counted as contact
    exception_radius_m: 0.04     # [m] the jaws may touch the target cane this close to the cut
    jaw_geometries: [shear_blade, shear_anvil]
    throat_opening_m: 0.030      # [m] the open jaws: nothing but the target cane may lie in this
    throat_thickness_m: 0.004    # [m]   box at the cut (width x blade plane +-2 mm x depth along z;
    throat_depth_m: [-0.015, 0.025] # [m] the validator's cut.jaw_opening_m and jaw_depth_m)
    self_collision: true
    convex_hulls: true           # robot meshes as convex hulls (conservative, faster)
    capsule_piece_length_m: 0.02 # [m] capsules are split into pieces this long
    mesh_chunk_size_m: 0.1       # [m] meshes are split into chunks this size
    floor_z_m: null              # [m] floor height in the base frame (null: a scene folder's ground, else none)
  transit:
    check_step_deg: 1.0          # [deg] dense check step of the largest joint motion
    rrt_max_checks: 3000         # validity checks one RRTConnect run may spend (a count: the same on every machine)
    simplify_max_checks: 400     # validity checks its path's simplification may spend
    rrt_range_rad: 0.0           # [rad] 0 = OMPL's default range
    retract_distance_m: 0.15     # [m] transit via backing off both ends along -z, before RRT
    rrt_attempts: 2              # RRTConnect runs before a transit fails (none found / collides)
    random_seed: 1               # each RRTConnect run's seed is made from it, its ends and its attempt
    spline_waypoint_step_rad: 0.05 # [rad] RRT polyline resampled before toppra
  timing:
    controller_rate_hz: {ur5_shear: 125.0, panda_shear: 1000.0}
    default_rate_hz: 125.0
    velocity_scale: 1.0          # fractions of the robot's limits
    acceleration_scale: 1.0
    jerk_scale: 1.0
    path_limit_margin: 0.95      # toppra sees this fraction of the limits
    toppra_gridpoints: 100
  gate:
    position_tolerance_rad: 1.0e-6 # [rad]
    relative_tolerance: 1.0e-6   # on velocity and acceleration limits
    jerk_tolerance: 0.02         # on the finite-difference jerk
    continuity_tolerance: 1.0e-6
    max_replans: 5               # cuts the gate may drop before the plan fails
  ordering:
    policy: optimal              # optimal, bottom-up, top-down, left-to-right
    exact_max_cuts: 8            # Held-Karp up to this many cuts, local search beyond
    local_search_time_s: 0.05    # [s] 2-opt / or-opt budget
  localisation:                  # pruning points + depth -> cut poses (prunebot/localisation/localise.py)
    depth:                       # robust depth of the cane's own mask pixels near a point
      window_px: 3               # [px] half side of the first window (doubles when too few)
      max_window_px: 24          # [px] largest half side
      min_valid_pixels: 3
      min_depth_m: 0.05          # [m] nearer depths are invalid
      max_depth_m: 5.0           # [m] farther depths are invalid
      front_quantile: 0.1        # this quantile of the valid depths is the cane's front
      behind_tolerance_m: 0.02   # [m] depths further behind the front are background
    approach: camera_ray         # camera_ray (along the ray through the cut) or fixed
    fixed_approach_base: [1.0, 0.0, 0.0]   # approach direction in the base frame (fixed)
    surface_to_centreline: true  # move points from the visible surface to the cane axis
    radius_window_px: 2          # [px] search for the mask's half width around the cut
    min_radius_m: 0.001          # [m] reported cane radius is clipped to this range
    max_radius_m: 0.03
    selected_only: true          # localise only the points the pruning policy selected
    min_internode_m: 0.025       # [m] a counted internode above the basal one shorter than this
                                 #   ends at a node counted twice (node_spacing.py; 0: no check)
    short_internodes: uncertain  # such a cut: uncertain (not planned) or recount (merge the node,
                                 #   move the cut up; 10 seeds: perfect 91 -> 100 done, wrong 5 -> 5,
                                 #   degraded 45 -> 48 done but wrong 11 -> 15, so not the default)
    nodes_inside_internode: uncertain  # a cut whose internode holds another node of its cane along
                                 #   its centre line (counted out of order): uncertain or ignore
    region:                      # where along the internode a cut is valid (internode_region.py)
      bud_clearance_m: 0.01      # [m] the valid interval starts this far above the kept node
      upper_clearance_m: 0.005   # [m] ... and ends this far below the next node
      nominal_internode_m: 0.05  # [m] next node not seen: end this far above the kept node (or
                                 #   at the visible end): the short end of 5-12 cm internodes
      max_internode_m: 0.15      # [m] a next node farther up is not the next one (nodes missed)
      step_m: 0.005              # [m] centre-line sample spacing (bands of geodesic distance)
      min_samples: 3             # centre-line points with depth needed, both ends included
      closing_px: 3              # [px] closing kernel joining mask pieces split by nodes
      min_piece_px: 6            # mask pieces smaller than this are ignored
    without_region: uncertain    # a cut whose region cannot be built: uncertain | point (planned at its
                                 #   point alone, a region of zero length)
  perceived_vine:                # obstacles from perception: 3-D cane/cordon centre lines
    depth:                       # robust mask depth per centre-line point (as above)
      window_px: 3
      max_window_px: 24
      min_valid_pixels: 3
      min_depth_m: 0.05
      max_depth_m: 5.0
      front_quantile: 0.1
      behind_tolerance_m: 0.02
    step_m: 0.02                 # [m] centre-line point spacing (bands of geodesic distance)
    min_step_px: 3.0             # [px] narrowest band
    closing_px: 3                # [px] closing kernel joining mask pieces split by nodes
    min_piece_px: 6              # mask pieces smaller than this are ignored
    radius_margin_m: 0.0         # [m] added to every perceived radius
    min_radius_m: 0.002          # [m] perceived radii are clipped to this range
    max_radius_m: 0.06
    border_extension_m: 0.3      # [m] a cane leaving the image goes on this far beyond it, straight
    base_gap_m: 0.1              # [m] a cane starting this near its parent's line gets a base piece from it
    spur_radius_fraction: 0.5    # a base piece on a cordon is at least this share of its radius (a spur)
    node_pieces: true            # each detected node of a traced cane is a capsule of its own (vine.capsules)
    node_radius_ratio: 1.5       # a node piece is at least this many times its cane's radius (nodes swell)
    node_length_fraction: 0.5    # it reaches this share of its radius along the cane on each side
  occupancy:                     # unseen space as obstacles (prunebot/localisation/occupancy.py)
    enabled: false               # add the capture's occupied and unknown voxels to the perceived obstacles
    voxel_m: 0.02                # [m] voxel side
    pixel_stride: 2              # [px] depth pooled by its minimum over blocks this wide
    min_valid_fraction: 0.5      # a voxel is seen free when this share of its pixels has depth ...
    free_margin_m: 0.005         # [m] ... and every depth lies this far beyond the voxel
    max_voxels: 2000000          # most voxels in the envelope (an error beyond)
    near_cut_subdivision: 4      # voxels near a cut are re-tested split this many ways a side
    near_cut_margin_m: 0.02      # [m] near a cut: within the exception radius plus this of its region
    envelope:                    # the volume mapped; outside it nothing counts as unknown
      lateral_half_m: 0.25       # [m] across the row, either side of the row line
      height_m: 2.0              # [m] from the ground up
      along_row_half_m: 1.0      # [m] along the row either side of the robot base
      margin_m: 0.15             # [m] no row frame: the perceived vine's bounding box grown by this
  unexplained_surface:           # depth points no obstacle piece explains are obstacles (prunebot/planning/unexplained_surface.py)
    enabled: true                #   (perceived obstacles: the capture, every further view and the arrival view)
    stride_px: 4                 # [px] every 4th pixel on both axes
    max_range_m: 1.5             # [m] farther depths are left out
    explained_m: 0.02            # [m] a point this near a piece's surface (or bounding box) is that piece
    cell_m: 0.01                 # [m] unexplained points are binned into cells this size ...
    min_points: 3                #   ... and a cell with fewer is noise
    block_m: 0.1                 # [m] cells grouped into octree pieces this size (released whole at the start)
  view_fusion:                   # scan views' canes join the perceived obstacles (prunebot/localisation/view_fusion.py)
    step_m: 0.005                # [m] their centre lines resampled this finely
    tolerance_m: 0.015           # [m] beyond the two radii: a sample this near a kept line is the same wood
                                 #   (unless another line of the view lies nearer to that kept line)
    guess_clearance_m: 0.003     # [m] beyond its radius: a view's guessed stretch an image saw this empty is dropped
    nodes:                       # their nodes join the capture's count (prunebot/localisation/node_fusion.py)
      enabled: true
      tolerance_m: 0.012         # [m] beyond the cane's radius: a view's node this near its centre line is on it
      ambiguity_m: 0.01          # [m] a second cane at most this farther: the node is on neither
      same_node_m: 0.02          # [m] closer along the cane: the same node (internodes are 5-12 cm)
      min_views: 2               # views that must see a node the capture missed
    cuts:                        # their cuts on canes the capture did not see (prunebot/localisation/view_cuts.py)
      enabled: true              # only where a second view saw the wood and no view a node inside
      tolerance_m: 0.015         # [m] beyond the two radii: a view's cut this near a capture cane is on it
      same_cut_m: 0.03           # [m] two views' cuts this close are the same cut
      min_views: 2               # views that must see a cut's wood, its own included (1: every cut)
      corroboration_m: 0.008     # [m] beyond the two radii: a view's line this near the cut's interval saw it
      corroborated_fraction: 0.8 # share of the cut's valid interval a view's lines must pass near
      node_tolerance_m: 0.012    # [m] beyond the radius: another view's node this near the region lies on it
      node_margin_m: 0.005       # [m] such a node this far inside the valid interval makes the cut uncertain
      missed_node_m: 0.02        # [m] another view's node below the kept node this far along the cane from
                                 #   every node the cut's own view saw there: a node it missed (uncertain)
  scan:                          # further eye-in-hand views at each station (prunebot/planning/scan_views.py)
    views:                       # camera moves in the capture image's plane [m], then turns [deg], in the order taken
      - {name: left, right_m: -0.15, up_m: 0.0}
      - {name: up, right_m: 0.0, up_m: 0.15}
      - {name: right, right_m: 0.15, up_m: 0.0}
      # Views turned about the camera's centre see beside the image (docs/planning.md measures
      # them): e.g. {name: pan-right, pan_deg: 55.0}, {name: pan-right-up, pan_deg: 55.0,
      # tilt_deg: 30.0}, {name: tilt-up, tilt_deg: 35.0}, ... in a ring round the capture.
    aim_distance_m: 0.45         # [m] every view looks at this point of the capture's optical axis
    position_tolerance_m: 0.002  # [m] a view's camera pose reached within this
    arrival_back_m: 0.15         # [m] the arm arrives with the camera this far back along the capture's
                                 #   axis, looks, and moves on to the capture only where that is free
                                 #   (else it captures from there); 0: it arrives at the capture
