# The VO without loop closing: the baseline of the loop rows (docs/results/vo.md: loop closing).
# Result (bash scripts/bench_vo.sh, 700-frame orbits of synthetic seeds 1-5): SE(3) ATE 0.57 / 0.88 / 1.81 / 0.49 / 0.35 % without, 0.16 / 0.15 / 1.81 / 0.21 / 0.11 % with loop closing (seed 3 finds no loop).
loop_closure: false
