# Heatmap semantics (DESIGN.md §3): a worker is a disk counted in every cell it overlaps.
human_radius_m: 0.3
frame_rate_hz: 1.0
