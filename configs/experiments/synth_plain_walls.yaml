# s2d synth: every wall and the ceiling one flat colour (plain paint), the rest
# of the room as configs/synth.yaml has it. Features come only from the
# furniture, the floor and the pictures: the VO stress rooms of
# scripts/bench_vo.sh (synth_plain_seedN) and scripts/vo_sweep.sh (p1-p5).
#   s2d synth --config configs/experiments/synth_plain_walls.yaml --seed 2 -o out/plain2
plain_wall_chance: 1
