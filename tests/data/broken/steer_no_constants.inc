# Helper of mode_turn_go_constants.rules: results steer, speed but no watch-turn-go constants.
input phi in [-180, 180] nan 0 { Z = triangle(-180, 0, 180) }
output o in [0, 1] { G = triangle(0, 1, 1) }
implication product
aggregation sum
if phi is Z then o is G
command steer = phi
command speed = 75 * o
