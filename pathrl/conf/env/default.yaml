# Vehicle and batched env (SPEC section 1).
num_envs: 128              # agents in the one batched env, an integer >= 1
speed: 40                  # world units per second, > 0 (10 units a step)
dt: 0.25                   # seconds per step, > 0 (the paper's Ts)
max_turn_deg: 15           # |heading change| per step, deg, in (0, 180] (turn radius 38.2)
max_steps: 300             # episode limit in steps, an integer >= 1: a timeout is a truncation
smart_heading: true        # true: the paper's smart initial heading (SPEC section 5); false: initial_heading
initial_heading: 0         # without smart heading: an angle in degrees, or "goal" (straight at the destination)
heading_inflate: 1.05      # smart heading aims past a circle this many times wider than the zone, >= 1
start_mix: 0.0             # with scenario.start set: this share of training starts is drawn over the whole start
                           # square, in [0, 1]
start_margin: 0            # without scenario.start: training starts are drawn over start_region widened by this on
                           # every side (kept inside world), world units >= 0; 0: start_region itself
random_heading_share: 0.0  # this share of training starts begins at a uniform random heading instead of the smart
                           # (or initial_heading) one, in [0, 1]; 0: none (the policy of one heading per start)
