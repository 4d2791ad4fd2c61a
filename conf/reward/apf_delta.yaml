# The paper's proposal, eq. e:reward (SPEC section 4):
#   w1 [N(P_{t+1},Pf,S1) - N(P_t,Pf,S1)] - w2 sum_i [N(P_{t+1},P_i,S2) - N(P_t,P_i,S2)] - w3 |A[deg]|^2 - step_penalty
name: apf_delta
w1: 5000
w2: 10
w3: 0.1                    # the paper prints -0.1; with "- w3 |A|^2" that would reward turning (SPEC 4)
S1: [[57600, 100], [100, 57600]]
S2: [[57100, 100], [100, 57100]]
step_penalty: 10           # on every step that does not reach the destination
# terminal terms (not in the paper; 0 = the paper's reward)
goal_bonus: 0
collision_penalty: 0
out_of_bounds_penalty: 0
timeout_penalty: 0
scale: 1.0                 # multiplies every term (does not change the optimal policy)
