# Perception settings: segmentation -> plant graph -> pruning points.
# Loaded as prunebot.perception.settings.PerceptionSettings (prunebot.settings.load_settings);
# unknown keys are errors.
version: 1

coco:
  # COCO category name -> class (cordon | cane | node). Case-insensitive; "_" and "-" read as spaces.
  category_names:
    main cordon: cordon
    cordon: cordon
    cane: cane
    node: node
  # For a COCO results file (a bare list of detections, no category names): category id -> class.
  result_category_ids:
    1: cordon
    2: cane
    3: node
  # error | ignore: what to do with a category that maps to no class.
  unknown_categories: error

# Minimum detector score kept per class (ground truth has score 1).
score_thresholds:
  cordon: 0.5
  cane: 0.5
  node: 0.5

# Algorithm 1 of the paper (connections between masks).
connections:
  dilation_px: 5  # side of the square dilation kernel [px]
  max_iter: 10    # tries per mask: the first undilated, then one more dilation each
  n: 3            # vertical slots; the overlap must lie in the bottom one

depth_attachment:    # with a depth image, canes growing downwards attached to the cordon
  enabled: true
  tolerance_m: 0.03  # [m] largest depth step between the cane and the cordon at the contact
  window_px: 15.0    # [px] pixels this close to the contact give each side's depth
  end_px: 30.0       # [px] the contact must lie at an end of the cane

node_depth:          # with a depth image, a node goes only to a cane at its depth
  enabled: true
  tolerance_m: 0.006 # [m] largest depth difference between a node and its cane
  by: axis           # among those: the cane whose axis passes nearest the node (overlap: most pixels in its box)
  axis_window_radii: 3.0  # a cane's axis near a node: its pixels within this many node radii

cane_joining:        # canes an occluder splits into pieces, joined again
  enabled: true
  max_gap_px: 40.0          # [px] tip of the lower piece to the base of the upper one
  max_bend_deg: 30.0        # [deg] the pieces run on in one direction
  min_hidden_fraction: 0.6  # the gap must be hidden: by another instance, or at the cane's depth
  max_depth_step_m: 0.03    # [m] the two ends at about one depth (with a depth image)
  hidden_depth_m: 0.01      # [m] a gap pixel this near the pieces' depth is wood on the cane
  max_rounds: 4

checks:
  bbox_mask_min_iou: 0.5   # report boxes that disagree with their masks below this IoU

pruning:
  policy: spur        # spur: cut just above the last kept node; guyot: renew a Guyot head
  nodes_to_keep: 2
  guyot:              # used when policy is guyot (docs/datasets.md, "Guyot pruning")
    cane_nodes: 8                   # buds kept on next year's cane
    spur_nodes: 2                   # buds kept on the renewal spur
    shoot_depth: 2                  # cordon 0 -> last year's spur and cane 1 -> shoots 2
    thickness_tolerance: 0.15       # shoots this close to the thickest count as equal
    without_nodes: nominal_internode   # or base_cuts_only
    nominal_internode_px: 140       # assumed internode when buds are not detected [px]
    base_cut_offset_px: 10          # removal cuts this far above a shoot's base [px]
