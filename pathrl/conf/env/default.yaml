# Vehicle and batched env (SPEC section 1).
num_envs: 128              # agents in the one batched env (64 before the seventh session, 2026-12-18)
speed: 40                  # units per second (10 units a step)
dt: 0.25                   # seconds per step (the paper's Ts)
max_turn_deg: 15           # |heading change| per step, degrees (turn radius 38.2)
max_steps: 300             # episode limit: a timeout is a truncation
smart_heading: true        # the paper's smart initial heading (SPEC section 5)
initial_heading: 0         # without smart heading: degrees, or "goal" (straight at the destination)
heading_inflate: 1.05      # smart heading aims past a circle this much wider than the zone
start_mix: 0.0             # with scenario.start set: this fraction of training starts is drawn over the whole start square
