# Three zones, eq. e:reward1 (SPEC section 4):
#   w1 [N(P_{t+1},Pf,S1) - N(P_t,Pf,S1)] - w2 sum_i N(P_{t+1},P_i,S2) - w3 |A[deg]|^2 - step_penalty
name: apf_multi
w1: 5000
w2: 120
w3: 0.1
S1: [[40000, 100], [100, 40000]]   # eq. e:Msigma: S1 = S2
S2: [[40000, 100], [100, 40000]]
step_penalty: 10
goal_bonus: 0
collision_penalty: 0
out_of_bounds_penalty: 0
timeout_penalty: 0
scale: 1.0
