# The seed factory of STAR D5.8 §3.2 (Figure 10): a 100 m square of walls in a 120 m world.
id: seed
objects_xml: data/layouts/seed_factory_objects.xml   # relative to paths.shared
cell_m: 1.0
# Heatmap area (xmin, ymin, xmax, ymax): the 100 m square of the outer walls. Pinned because one
# inner wall of the seed file pokes 0.34 m through the top wall.
bounds: [-50.0, -50.0, 50.0, 50.0]
