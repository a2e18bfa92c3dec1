# The README's Python example: the paper's machine, its initial reading, and a certified move.
import tripod

robot = tripod.Robot()                      # the paper's machine; or tripod.Robot.from_file("my.yaml")
x, y, z, phi = robot.fk([1.400, 1.500, 1.352, 0.903])
print(f"M0 = ({x:.4f}, {y:.4f}, {z:.4f}) m, phi0 = {phi:.4f} rad")
move = robot.plan([1.400, 1.500, 1.352, 0.903], [0.1, 1.4, 0.2])
print(f"T = {move.T:.3f} s, feasible: {move.feasible}")
tr = move.trajectory()                      # numpy columns, as the tool's CSV: t, l1..l4, x, y, z, phi, F1..F4
print(f"peak link 4 force {abs(tr.F4).max():.0f} N")
