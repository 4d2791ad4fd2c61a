# The paper's baseline, eq. e:reward2 (SPEC section 4):
#   w1 N(P_t,Pf,S1) - w2 sum_i N(P_t,P_i,S2) - w3 |A[deg]|^2
name: apf_static
w1: 5000
w2: 10
w3: 0.1
S1: [[57600, 100], [100, 57600]]
S2: [[57100, 100], [100, 57100]]
step_penalty: 0            # eq. e:reward2 has no step penalty
goal_bonus: 0
collision_penalty: 0
out_of_bounds_penalty: 0
timeout_penalty: 0
scale: 1.0
