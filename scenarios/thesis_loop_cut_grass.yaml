# Thesis 4.4.6 loop-closing test 3 (Table 4.1: 35.5 m on cut grass, 35.39 %) under the thesis's
# conditions: thesis_loop_textured.yaml's rover cameras and error budget on low-texture cut grass
# that the wind moves, a 9 m x 9 m loop (36 m).
#   furrow sim scenarios/thesis_loop_cut_grass.yaml --out out/datasets/thesis_loop_cut_grass
name: thesis_loop_cut_grass
base: thesis_loop_textured.yaml
seed: 43
vehicle:
  manoeuvre: {pattern: square_loop, side_m: 9, turn: left}
texture: cut_grass
