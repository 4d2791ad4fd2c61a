# The paper's baseline, eq. e:reward2 (SPEC section 4):
#   w1 N(P_t,Pf,S1) - w2 sum_i N(P_t,P_i,S2) - w3 |A[deg]|^2
name: apf_static
w1: 5000
w2: 10
w3: 0.1
S1: [[57600, 100], [100, 57600]]
S2: [[57100, 100], [100, 57100]]
step_penalty: 0            # eq. e:reward2 has no step penalty
# Terminal terms are not in the paper (SPEC section 4). pathrl's default adds a failure
# penalty: a collision is then never cheaper than flying on (no "die early"); on one zone it halves
# the training time to the same coverage; on three it takes leaving the world from -321 to -1025
# (docs/results.md). The paper's reward exactly: experiment=paper_reward.
goal_bonus: 0
collision_penalty: 1000    # subtracted when a step enters a zone
out_of_bounds_penalty: 1000  # subtracted when a step leaves scenario.world
timeout_penalty: 0         # a timeout is a truncation: the critic bootstraps through it
scale: 0.01                # multiplies every term: returns of order 10 for the critic; the optimal policy is unchanged
shaping_gamma: null        # (applies to the difference rewards only)
w4: 0                      # the navigation potential -w4 D(P) (D: obstacle-aware distance to the goal; pathrl/rewards.py), shaped like the Gaussians
