"""Image processing for the pursuer: marker detection and tracking, bearings, state estimation (Sec. 4)."""
