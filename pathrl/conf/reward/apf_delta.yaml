# The paper's proposal, eq. e:reward (SPEC section 4):
#   w1 [N(P_{t+1},Pf,S1) - N(P_t,Pf,S1)] - w2 sum_i [N(P_{t+1},P_i,S2) - N(P_t,P_i,S2)] - w3 |A[deg]|^2 - step_penalty
name: apf_delta
w1: 5000                   # attraction to the destination (reward units per unit of the Gaussian N), finite
w2: 10                     # repulsion from each zone (reward units per unit of N), finite
w3: 0.1                    # energy: per |A|^2, A the turn in degrees; the paper prints -0.1, which with
                           # "- w3 |A|^2" would reward turning (SPEC 4)
S1: [[57600, 100], [100, 57600]]   # covariance of the destination's Gaussian, world units^2, positive definite
S2: [[57100, 100], [100, 57100]]   # covariance of each zone's Gaussian, world units^2, positive definite
step_penalty: 10           # subtracted on every step that does not reach the destination, finite
# Terminal terms are not in the paper (SPEC section 4). pathrl's default adds a failure
# penalty: a collision is then never cheaper than flying on (no "die early"); on one zone it halves
# the training time to the same coverage; on three it takes leaving the world from -321 to -1025
# (docs/results.md). The paper's reward exactly: experiment=paper_reward.
goal_bonus: 0              # added when a step reaches the destination, finite
collision_penalty: 1000    # subtracted when a step enters a zone, finite
out_of_bounds_penalty: 1000  # subtracted when a step leaves scenario.world, finite
timeout_penalty: 0         # subtracted when an episode reaches env.max_steps, finite; a timeout is a
                           # truncation: the critic bootstraps through it
scale: 0.01                # multiplies every term, > 0: returns of order 10 for the critic; the optimal policy
                           # is unchanged
shaping_gamma: 0.99        # potential-based shaping's gamma, in (0, 1] (= agent.gamma; pathrl/rewards.py): no pay for
                           # circling the goal; null: the paper's plain differences (experiment=paper_reward)
w4: 1                      # the navigation potential -w4 D(P), >= 0 (D: obstacle-aware distance to the goal;
                           # pathrl/rewards.py), shaped like the Gaussians; 1 = step_penalty / step length: -D is the
                           # value of flying the shortest path; 0: off (the paper's reward)
