# The paper's proposal, eq. e:reward (SPEC section 4):
#   w1 [N(P_{t+1},Pf,S1) - N(P_t,Pf,S1)] - w2 sum_i [N(P_{t+1},P_i,S2) - N(P_t,P_i,S2)] - w3 |A[deg]|^2 - step_penalty
name: apf_delta
w1: 5000
w2: 10
w3: 0.1                    # the paper prints -0.1; with "- w3 |A|^2" that would reward turning (SPEC 4)
S1: [[57600, 100], [100, 57600]]
S2: [[57100, 100], [100, 57100]]
step_penalty: 10           # on every step that does not reach the destination
# Terminal terms are not in the paper (SPEC section 4). pathrl's default adds a failure
# penalty: a collision is then never cheaper than flying on (no "die early"); on one zone it halves
# the training time to the same coverage; on three it takes leaving the world from -321 to -1025
# (docs/results.md). The paper's reward exactly: experiment=paper_reward.
goal_bonus: 0
collision_penalty: 1000    # subtracted when a step enters a zone
out_of_bounds_penalty: 1000  # subtracted when a step leaves scenario.world
timeout_penalty: 0         # a timeout is a truncation: the critic bootstraps through it
scale: 0.01                # multiplies every term: returns of order 10 for the critic; the optimal policy is unchanged
shaping_gamma: 0.99        # potential-based shaping (= agent.gamma; pathrl/rewards.py): no pay for circling the goal;
                           # null: the paper's plain differences (experiment=paper_reward)
w4: 1                      # the navigation potential -w4 D(P) (D: obstacle-aware distance to the goal; pathrl/rewards.py),
                           # shaped like the Gaussians; 1 = step_penalty / step length: -D is the value of flying the
                           # shortest path (0: the paper's reward)
