"""The segmentation network: Mask R-CNN training, inference and COCO evaluation (torch)."""
