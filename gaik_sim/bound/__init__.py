"""Certified lower bounds on the exact formulation's optimum of T, A, E or FF_combined (`bound-cycle`).

The feasible set is `problems.analytic.ExactProblem`'s: configurations inside the joint ranges whose tool point
lies within limit_m[j] of point j (1e-6 m for a reachable point, the nearest distance plus the shared
slack for a point out of reach). Why every step under-estimates:

1. Parametrisation. A configuration is (arm branch, reach direction v, tool point p): v is the unit
   vector from the wrist centre to the tool point in the psi frame (`search.relaxation.wrist_direction`); given p
   and v, omega, theta, psi are one of four closed-form branches (`kinematics.inverse.arm_from_reach`: omega from the
   y equation, two solutions; the elbow from the planar triangle, two solutions; nothing else). rho's
   range keeps v within `search.relaxation.cap_rad` of x. So every feasible configuration has p in the ball of
   radius limit_m + 1e-9 about its point, v in the cap, and its arm joints = the branch's.
2. Relaxation (the wrist). The wrist's turn moves v by at most |d phi| + |d rho| + s |d epsilon| [rad]:
   phi and rho rotate v about one axis each; epsilon turns R4 x + t about x, moving its direction by
   2 asin(s sin(|d eps| / 2)) <= s |d eps|, s = |(t_y, t_z)| / |R4 x + t| = 0.196 (triangle inequality
   on the sphere along one joint at a time; tests/test_bound.py checks it on random pairs). Hence
     A_seg >= sum_arm |d q_i| + min(1, 1/s) angle(v_a, v_b),
     E_seg >= sum_arm e_i |d q_i| + min(e_phi, e_rho, e_eps / s) angle(v_a, v_b)       (e_i [W*s/rad]),
     T_seg >= max(max_arm |d q_i| / vel_i, angle(v_a, v_b) / (vel_phi + vel_rho + s vel_eps)),
   the sum for A and E with the wrist's true cost replaced by its least cost of turning v, and for T
   because |d q_i| <= vel_i T_seg for every joint (`search.relaxation.relaxed_weights` uses the same wrist weights:
   for E, rho's 5.0 W*s/deg, not epsilon's 2.6, since epsilon turns v only by s per rad).
   For E the wrist term is the larger of that and a bound from v's polar angle theta and azimuth
   alpha about the forearm axis x (`polar`, the whole argument in its docstring): v . Rx(phi) y = s
   cos(epsilon + gamma) ties phi to alpha -+ pi / 2 within delta = asin(s / sin theta) and rho to
   theta, so E_wrist >= e_phi (|d alpha| - the part of delta that epsilon's change buys)+ + e_rho
   |d zeta| (zeta: v's angle from x in the plane rho turns it in, within [zd(theta), theta]), taken
   over both sides (phi +- pi); it charges a sideways turn of v at phi's rate where the turn bound
   charges rho's in every direction (grid optimum 0.97 % below the best known cycle against 3.70 %,
   scripts/16_energy_relaxations.py).
   FF_combined = D_scale sum_j D_j + sum over segments of (w_E E_seg + w_T T_seg + w_A A_seg), in the
   paper's mixed units (`criteria.paper.Weights`: D in mm, w_E = 5 per W*h, w_T = 10 per s, w_A = 5
   per rad). Its segment part is w_E E_seg + w_A A_seg = sum_i (w_E e_i + w_A) |d q_i|, bounded as A and
   E (the wrist's least cost of turning v: min_k (w_E e_k + w_A) / s_k, s_k = 1, 1, s: a sum of
   c_k |d q_k| with sum_k s_k |d q_k| >= angle is at least min_k (c_k / s_k) angle), plus w_T T_seg,
   bounded as T: the sum of two lower bounds of its two parts.
3. Cells. The sphere of v is cut into (lat, lon) cells (pole along y); each cell of each point gives a
   state per arm branch and omega piece: intervals of omega, theta, psi containing the joints of every
   configuration with v in the cell and p in the ball (`enclose.arm_enclosure`, interval arithmetic
   with outward rounding; the ball of a point out of reach is cut into small boxes, dropped where they
   miss the ball or hold no configuration, and the hull taken), and the cell's centre and angular
   radius R (every v of the cell within R of the centre). Cells outside the cap and branches with
   empty intervals hold no feasible configuration and are dropped.
4. Segments. For two states the least |d q_i| is the gap between their intervals and the least angle is
   |c_a - c_b| - R_a - R_b (chord <= angle); `ring.pair_cost` combines them as in 2: never above the
   relaxed cost of any two configurations the states hold. E's polar term over two states takes the
   worst ends of theta (within R of the centre's), alpha (within asin(sin R / sin theta_c) of the
   centre's, any where a pole is within R), delta and sin theta: each term is monotone in them
   (`polar.polar_columns`, widened by 1e-7 rad for libm's rounding; `polar.polar_cost`).
   Nodes (FF_combined). Every configuration of a state has its tool point p in one of the boxes the
   state's hull was taken over: the boxes tile the ball's cube, and the ones dropped miss the ball (p
   is in it) or hold no configuration of any branch for a part of the cell (the enclosure is rigorous,
   so p's box, with the part holding v, is kept in p's branch and omega piece). So
   D_j = |p - P_j| >= min over those boxes of the distance from P_j to the box
   (`ball.box_distance_m`, rounded down), and D_scale D_j >= that times D_scale (1 - 1e-12): about
   zero at a reachable point (a 2e-6 m ball), close to the nearest distance at P9 once its cells and
   boxes are small. Each segment carries half of both its states' node costs, so a ring counts every
   point's exactly once (and stays symmetric for the backward pass); a ring closed within a group of
   start states (5) may start and end at two of them, then it counts half of each: the relaxed rings
   include every true ring at its true cost, so their least is still a lower bound.
5. Ring. Every feasible cycle picks one state per point (its cell, branch and piece), so its cost is at
   least the sum of the pair costs around that ring of states; the cheapest ring (`ring.ring_bounds`,
   exact min-plus dynamic programming; the closure at the start point is exact or, with many states
   there, relaxed to groups of states) is a lower bound. A cell whose every ring costs more than the
   best known feasible cycle (the limit) holds no better cycle and is closed; the bound reported is
   min(ring, limit), maximised over iterations.
6. Rounding. Interval ends are widened by at least 1 ulp after each correctly rounded operation and 4 ulp +
   1e-15 after each libm function (enclose.py), weights rounded down by 1e-12 relative, radii up; the
   DP's sums of non-negative terms carry a relative error below (N + 8) 2^-53 (FF_combined: about 6
   roundings per segment, (7 N + 1) 2^-53), and the ring is
   reported as ring (1 - 1e-12) - 1e-12. The DP prunes at limit (1 + 1e-12) + 1e-12, above the limit
   despite the comparisons' rounding; where it stops early it keeps a partial sum of a segment cost
   (the arm's gaps without the wrist term), which is never above the full cost. Skipping states does
   not change the DP's values: the partial-cost order skips a state only once its partial cost alone
   reaches every entry it could lower, the sweep (`ring._step`) only once a linear lower bound of
   partial cost plus pair cost (the signed weighted differences of interval ends, each at most the
   weighted gap; for a sum, plus the wrist weight times the direction centres' difference along a unit
   vector minus both radii, at most the chord's term) reaches the entry plus 1e-12 of the terms' size,
   far above that bound's few roundings (tests: bit for bit against the dense min-plus).
7. States cached. A cell's states depend on that cell alone, so those of a cell that stays open are
   kept from one iteration to the next (`BoundSearch`); a resumed run recomputes them, equal.
Refinement splits the open cells with the lowest rings in two (`search.BoundSearch`; for T and A the
ring less the cell's slack, `search.cell_slack`, so cells too small to gain go last): which cells are
split changes no step above, only how fast the bound rises as cells shrink, its slack about
proportional to their size.

Steps 1 to 4 are the reach-direction cells (`direction`), for arms with the paper's layout. Any arm whose
joints 2 and 3 are parallel (`kinematics.inverse.arm_layout`: the OPW arms and the UR's) takes wrist cells
(`wrist`, `search.CELL_FAMILIES`) instead, with nothing relaxed:
1'. A configuration is (arm branch, joints 4-6, tool point p); given p and the wrist, joints 1-3 are one of
   the four closed-form branches of `arm_from_reach` for the reach u(q4, q5, q6) (the tool point in joint
   3's frame). A cell is a box of joints 4-6; `wrist.reach_box` encloses u over it (interval forward
   kinematics of the wrist) and `wrist.wrist_arm_enclosure` joints 1-3 over u's box and p's box, cut into their
   pieces inside the ranges (a range wider than 2 pi holds a configuration at more than one turn).
2'. A state holds all six joints' intervals (the wrist's are its cell), so the pair cost is each
   objective's own segment cost of the least |d q_i| (`wrist.wrist_weights`: A, E sums, T the max,
   FF_combined both), without a wrist term (its direction centres and radii are 0). A wrist joint that
   does not move the tool point (joint 6 with the tool on its axis) is left whole: its least cost is then
   0, which holding it still attains.
Steps 4 to 7 are shared: `ball.ball_rows` cuts the balls, `ring` closes the ring.
"""

from .search import BoundSearch
from .settings import BOUND_OBJECTIVES, BoundSettings

__all__ = ["BOUND_OBJECTIVES", "BoundSearch", "BoundSettings"]
