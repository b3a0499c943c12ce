# Settings of `prunebot demo` (prunebot.demo.pipeline.DemoSettings). Unknown keys are errors.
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
  obstacles: perceived                  # the planner's collision scene: perceived | scene
  dynamic: false                        # also execute under PyBullet position control
  media: true                           # renders at each cut, joint plots, GIF
