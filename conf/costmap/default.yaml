# Average heatmap -> cost map -> distance fields (STAR §5.2, Figures 26 and 27).
# Occupancy probability thresholds between cost levels (four, as in STAR's Figure 26).
thresholds: [0.01, 0.03, 0.06, 0.12]
# Traversal cost of each level (level 0 = below the first threshold), one more than thresholds.
level_costs: [1.0, 2.0, 4.0, 8.0, 16.0]
# AMR body radius: cells whose centre is closer to an obstacle are obstacles too.
robot_radius_m: 0.35
# Layouts whose cost maps and fields are drawn to reports/costmaps/.
figures: 3
