# The fleet level (seed §5.1). Logistic tasks carry goods from one working station to another:
# a Poisson stream of tasks between station types, with priorities and due times.
tasks:
  rate_per_h: 60
  pairs: [[1, 2], [2, 3], [3, 4], [4, 5], [5, 6], [6, 7], [7, 8], [8, 1]]   # [origin type, destination type]
  priority_weights: [1, 2, 4]   # relative frequency of priority 0 (most urgent), 1, 2
  due_s: [300, 600, 1200]       # seconds allowed after release, per priority
