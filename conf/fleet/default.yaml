# The fleet level (STAR §5.1). Logistic tasks carry goods from one working station to another:
# a Poisson stream of tasks between station types, with priorities and due times.
tasks:
  rate_per_h: 60
  pairs: [[1, 2], [2, 3], [3, 4], [4, 5], [5, 6], [6, 7], [7, 8], [8, 1]]   # [origin type, destination type]
  priority_weights: [1, 2, 4]   # relative frequency of priority 0 (most urgent), 1, 2
  due_s: [300, 600, 1200]       # seconds allowed after release, per priority
# The AMRs. Speed: the path follower's (rl.env.speed_mps). Battery in seconds of driving; it
# charges at the robot's bay beside the charger.
robots:
  count: 3
  battery_s: 3600
  charge_rate: 4.0        # battery seconds gained per second at the bay
  recharge_below: 0.25    # go charging below this share; dispatch keeps it as a reserve
  resume_above: 0.8       # a robot charging takes tasks again above this share
  handling_s: 30          # loading, and unloading, each
charger: auto             # [x, y] in metres, or auto: the wall cell nearest all working stations
yield_s: 5                # seconds held up by other robots before a sidestep
follower: agent           # what moves the robots: agent or a baseline (heatfleet.followers)
compare: [agent, shortest, costmap, replan]   # the followers of the fleet stage's table
urgency:                  # the priority-aware follower: urgent tasks driven by another follower
  follower: shortest      # drives urgent tasks (a planning baseline without beliefs)
  priorities: [0]         # priorities whose tasks are always urgent
  slack_s: 120            # a task is urgent with less slack than this (due - now - fastest completion, s)
  compare: [agent, costmap]   # followers the fleet stage also runs priority-aware (rows <follower>_urgent)
layouts: [star_factory, wfc_006]  # layouts with a recorded run for the fleet (stage fleet_runs)
run:
  workers: 100
  seed: 3                 # a test seed of `split` that no other stage simulates
  duration_s: 7200        # 2 hours
gif_start_s: 900          # the animation: from this second of the run, for gif_seconds
gif_seconds: 120
n_jobs: 2                 # fleet simulations (layout x follower) in parallel processes
