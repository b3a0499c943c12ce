# Settings of `prunebot demo` (prunebot.pipeline.demo.DemoOptions). Unknown keys are errors.
version: 1
demo:
  # Merged over config/sim.yaml: a network-like segmentation and RealSense-like depth, so the
  # demo perceives what a robot in the field would, not the simulator's ground truth.
  sim:
    degrade:
      miss_probability: {cordon: 0.0, cane: 0.05, node: 0.1}   # missed instances
      boundary_px: 1.0                  # mask boundaries eroded or dilated by about a pixel
      split_occluded_probability: 0.2   # canes split where something crosses them
      merge_probability: 0.05           # touching neighbours merged
      false_positives_per_image: 1.0    # spurious detections (Poisson mean)
      score_noise: 0.1
    depth_noise:
      subpixel_px: 0.08                 # D435 disparity noise
      thin_hole_width_px: 3.0           # holes on structures thinner than 3 px ...
      thin_hole_probability: 0.5        # ... half of the time
      edge_hole_jump_m: 0.05            # holes at depth edges
      dropout_probability: 0.005
      quantisation_m: 0.001             # D435 depth unit
  # Robot base offsets along the row [m] (the row frame's +y; each shifts scene.T_base_row), in
  # the order the platform stops there. Measured on the config/sim.yaml vines of seeds 0-49, UR5:
  # - the true cuts lie at -1.62..1.13 m along the row, 90 % of them within -0.57..0.54 m;
  # - the capture camera sees cuts from 0.23 m behind to 0.41 m ahead of the base (a window
  #   0.64 m wide): 44 % of the true cuts from a single station at 0;
  # - the UR5 reaches cuts over that window and beyond (seeds 0-19, against the true vine
  #   meshes: a valid cut candidate for 34-67 % of the true cuts in every 0.1 m band out to
  #   0.7 m either side), so the camera, not the reach, sets the spacing.
  # True cuts in the image of some station: [-0.4, 0, 0.4] 90.5 %, [-0.5, 0, 0.5] 92.8 %, four
  # at [-0.75, -0.25, 0.25, 0.75] 93.1 %. Three stations 0.5 m apart cover -0.73..0.91 m with
  # 0.14 m of overlap; on seeds 0-9 they did 33 (degraded) and 67 (perfect) of the 150 true
  # cuts, 0.4 m apart 31 and 61. [0.0] is the single view.
  stations_m: [-0.5, 0.0, 0.5]
  # A localised cut this close to a cut planned at an earlier station (row frame) is left out.
  # The same cut localised from two stations lies 0-5 mm apart (up to 29 mm seen); 10 % of the
  # true cuts have another true cut within 31 mm (canes of one spur).
  same_cut_distance_m: 0.03
  obstacles: perceived                  # the planner's collision scene: perceived | scene
  # Each station also perceives the capture and scan views of the station before it, their camera
  # poses carried by the base's move along the row (odometry): their canes join the obstacles
  # only where this station's own images did not look (the arm reaches past its own view's edge
  # into wood the last station saw); their nodes join the count and they corroborate the views'
  # cuts, but make no cuts of their own (a far, oblique view's count moved two below the kept node).
  earlier_views: true
  # What the planner is fed: perceived (perception + localisation on each capture) or oracle
  # (the true cuts each station sees, with their true regions, against the true vine meshes:
  # the arm and the planner measured alone; `obstacles` is then not used).
  inputs: perceived
  dynamic: false                        # also execute under PyBullet position control
  media: true                           # renders at each cut, joint plots, GIF
