# STAR's Engineer1-4 (STAR D5.8 §3.2): cycles of station types, 30 s of work at types
# 1, 2, 4, 5, 7, 8 and 10 s at 3 and 6, a coffee before a cycle with probability 0.1.
profiles:
  Engineer1: {share: 0.25, cycle: [1, 2, 3]}
  Engineer2: {share: 0.25, cycle: [5, 6, 7, 8]}
  Engineer3: {share: 0.25, cycle: [4, 3, 6, 8]}
  Engineer4: {share: 0.25, cycle: [7, 2, 4, 5, 1]}
work_time:
  type1: {dist: normal, mean: 30, sd: 6}
  type2: {dist: normal, mean: 30, sd: 6}
  type3: {dist: normal, mean: 10, sd: 2}
  type4: {dist: normal, mean: 30, sd: 6}
  type5: {dist: normal, mean: 30, sd: 6}
  type6: {dist: normal, mean: 10, sd: 2}
  type7: {dist: normal, mean: 30, sd: 6}
  type8: {dist: normal, mean: 30, sd: 6}
coffee_probability: 0.1
coffee_time: {dist: normal, mean: 20, sd: 5}
speed: {mean: 1.3, sd: 0.15, min: 0.8, max: 1.8}
radius_m: 0.3
# workers come in through the gate over the first window_s seconds
arrival: {process: uniform, window_s: 200}
