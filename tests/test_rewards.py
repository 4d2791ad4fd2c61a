"""The APF rewards (SPEC section 4, eqs. e:reward, e:reward2, e:reward1), term by term.

The reference values come from a plain-Python re-implementation of each formula
below (``math`` only, no call to pathrl.rewards), checked once against a number
worked out by hand.
"""

import math

import pytest
import torch
from tensordict import TensorDict

from pathrl.config import load_group
from pathrl.env import make_env
from pathrl.rewards import APFReward, Outcome, normalized_gaussian

S1 = [[57600.0, 100.0], [100.0, 57600.0]]
S2 = [[57100.0, 100.0], [100.0, 57100.0]]
S_MULTI = [[40000.0, 100.0], [100.0, 40000.0]]
GOAL = (-200.0, -400.0)
ONE_ZONE = [(0.0, 0.0)]
THREE_ZONES = [(0.0, 0.0), (200.0, -400.0), (-300.0, 200.0)]


# ------------------------------------------------------------ plain-Python reference
def ref_n(p, mu, s):
    """exp(-0.5 (p - mu)^T S^-1 (p - mu)) with the 2x2 inverse written out."""
    (a, b), (c, d) = s
    det = a * d - b * c
    dx, dy = p[0] - mu[0], p[1] - mu[1]
    q = (d * dx * dx - (b + c) * dx * dy + a * dy * dy) / det
    return math.exp(-0.5 * q)


def ref_terms(
    name,
    p0,
    p1,
    a_rad,
    outcome,
    w1,
    w2,
    w3,
    s1,
    s2,
    centers,
    step_penalty=10.0,
    goal_bonus=0.0,
    collision_penalty=0.0,
    out_of_bounds_penalty=0.0,
    timeout_penalty=0.0,
    scale=1.0,
    shaping_gamma=None,
    w4=0.0,
    distance=None,
):
    """Each term of one step's reward. ``shaping_gamma`` (potential-based shaping) multiplies the potentials
    at ``p1`` in the difference terms; ``w4`` adds the navigation potential ``-w4 D`` shaped the same way, with
    ``D = distance(p)`` the shortest path's length to the goal."""
    k = 1.0 if shaping_gamma is None else shaping_gamma
    if name == "apf_delta":  # eq. e:reward
        att = w1 * (k * ref_n(p1, GOAL, s1) - ref_n(p0, GOAL, s1))
        rep = -w2 * sum(k * ref_n(p1, c, s2) - ref_n(p0, c, s2) for c in centers)
    elif name == "apf_static":  # eq. e:reward2
        att = w1 * ref_n(p0, GOAL, s1)
        rep = -w2 * sum(ref_n(p0, c, s2) for c in centers)
    else:  # apf_multi, eq. e:reward1
        att = w1 * (k * ref_n(p1, GOAL, s1) - ref_n(p0, GOAL, s1))
        rep = -w2 * sum(ref_n(p1, c, s2) for c in centers)
    if w4:
        att -= w4 * (k * distance(p1) - distance(p0))
    energy = -w3 * math.degrees(a_rad) ** 2
    step = 0.0 if outcome == Outcome.SUCCESS else -step_penalty
    terminal = {
        Outcome.SUCCESS: goal_bonus,
        Outcome.COLLISION: -collision_penalty,
        Outcome.OUT_OF_BOUNDS: -out_of_bounds_penalty,
        Outcome.TIMEOUT: -timeout_penalty,
    }.get(outcome, 0.0)
    out = {"attractive": att, "repulsive": rep, "energy": energy, "step": step, "terminal": terminal}
    return {k: v * scale for k, v in out.items()}


def test_reference_gaussian_against_a_hand_value():
    # S = [[57600, 100], [100, 57600]], offset (500, 700):
    #   det = 57600^2 - 100^2 = 3 317 750 000
    #   q = (57600 (500^2 + 700^2) - 2 * 100 * 500 * 700) / det = (42 624e6 - 70e6) / 3 317.75e6 = 12.826163
    #   exp(-q / 2) = exp(-6.4130815) = 0.0016401
    assert ref_n((300.0, 300.0), GOAL, S1) == pytest.approx(0.0016401, rel=1e-4)


def test_normalized_gaussian_hand_values():
    # S = diag(100^2, 100^2): a point 200 along x is 2 sigma away, exp(-0.5 * 4) = e^-2 = 0.1353353;
    # the mean itself gives the peak, 1.
    s_inv = torch.linalg.inv(torch.tensor([[1e4, 0.0], [0.0, 1e4]]))
    pts = torch.tensor([[200.0, 0.0], [0.0, 0.0], [0.0, -100.0]])
    got = normalized_gaussian(pts, torch.zeros(1, 2), s_inv)[:, 0]
    assert got.tolist() == pytest.approx([math.exp(-2.0), 1.0, math.exp(-0.5)], rel=1e-6)


def test_normalized_gaussian_with_correlation():
    s_inv = torch.linalg.inv(torch.tensor(S1, dtype=torch.float64))
    pts = torch.tensor([[300.0, 300.0], [-150.0, 20.0]], dtype=torch.float64)
    mus = torch.tensor([GOAL, (0.0, 0.0)], dtype=torch.float64)
    got = normalized_gaussian(pts, mus, s_inv)
    expected = [[ref_n(p, m, S1) for m in mus.tolist()] for p in pts.tolist()]
    assert got.tolist() == [pytest.approx(row, rel=1e-9) for row in expected]


def test_energy_term_takes_degrees():
    # A = 0.1 rad = 5.729578 deg; w3 |A|^2 = 0.1 * 32.82806 = 3.282806
    r = APFReward("apf_delta", 5000, 10, 0.1, S1, S2, goal=GOAL, centers=ONE_ZONE)
    p = torch.tensor([[300.0, 300.0]])
    terms = r.terms(p, p, torch.tensor([0.1]), torch.zeros(1, dtype=torch.long))
    assert terms["energy"].item() == pytest.approx(-3.282806, rel=1e-5)
    assert terms["attractive"].item() == 0.0 and terms["repulsive"].item() == 0.0


# a few steps: (p0, p1, action, outcome)
STEPS = [
    ((300.0, 300.0), (290.0, 300.0), 0.1, Outcome.RUNNING),
    ((-150.0, 260.0), (-158.0, 254.0), -0.26, Outcome.RUNNING),
    ((-205.0, -385.0), (-205.0, -395.0), 0.0, Outcome.SUCCESS),
    ((180.0, 160.0), (175.0, 151.3), 0.05, Outcome.COLLISION),
    ((745.0, 0.0), (755.0, 0.0), 0.0, Outcome.OUT_OF_BOUNDS),
    ((-600.0, 600.0), (-600.0, 610.0), -0.2, Outcome.TIMEOUT),
]

CASES = {
    "apf_delta": dict(w1=5000.0, w2=10.0, w3=0.1, s1=S1, s2=S2, centers=ONE_ZONE),
    "apf_static": dict(w1=5000.0, w2=10.0, w3=0.1, s1=S1, s2=S2, centers=ONE_ZONE, step_penalty=0.0),
    "apf_multi": dict(w1=5000.0, w2=120.0, w3=0.1, s1=S_MULTI, s2=S_MULTI, centers=THREE_ZONES),
}
TERMINAL = dict(goal_bonus=100.0, collision_penalty=50.0, out_of_bounds_penalty=30.0, timeout_penalty=7.0)


def _reward(name, **extra):
    c = CASES[name]
    return APFReward(
        name,
        c["w1"],
        c["w2"],
        c["w3"],
        c["s1"],
        c["s2"],
        goal=GOAL,
        centers=c["centers"],
        step_penalty=c.get("step_penalty", 10.0),
        **extra,
    )


@pytest.mark.parametrize("name", sorted(CASES))
@pytest.mark.parametrize("extra", [{}, TERMINAL, dict(TERMINAL, scale=0.01)], ids=["paper", "terminal", "scaled"])
def test_each_term_matches_the_formula(name, extra):
    r = _reward(name, **extra)
    p0 = torch.tensor([s[0] for s in STEPS], dtype=torch.float64)
    p1 = torch.tensor([s[1] for s in STEPS], dtype=torch.float64)
    a = torch.tensor([s[2] for s in STEPS], dtype=torch.float64)
    outcome = torch.tensor([s[3] for s in STEPS])
    terms = r.terms(p0, p1, a, outcome)
    total = r(p0, p1, a, outcome)
    c = CASES[name]
    for i, (q0, q1, act, out) in enumerate(STEPS):
        ref = ref_terms(name, q0, q1, act, out, **c, **extra)
        for key, value in ref.items():
            assert terms[key][i].item() == pytest.approx(value, rel=1e-4, abs=1e-6), (key, i)
        assert total[i].item() == pytest.approx(sum(ref.values()), rel=1e-4, abs=1e-5)


def test_terminal_terms_and_step_penalty():
    r = _reward("apf_delta", **TERMINAL)
    p = torch.zeros(5, 2) + torch.tensor([300.0, 300.0])
    outcome = torch.arange(5)  # running, success, collision, out_of_bounds, timeout
    terms = r.terms(p, p, torch.zeros(5), outcome)
    assert terms["terminal"].tolist() == [0.0, 100.0, -50.0, -30.0, -7.0]
    # the -10 a step applies to every step that does not reach the destination
    assert terms["step"].tolist() == [-10.0, 0.0, -10.0, -10.0, -10.0]


@pytest.mark.parametrize("name", ["apf_delta", "apf_static", "apf_multi"])
@pytest.mark.parametrize("reward_terms", [False, True])
def test_env_reward_equals_the_formula(name, reward_terms):
    """The env's reward for scripted steps equals the plain-Python formula at the positions it reports, with the
    shipped weights (apf_delta's: shaping and the navigation potential)."""
    scenario = "triple" if name == "apf_multi" else "single"
    cfg = dict(load_group("reward", name), **TERMINAL)  # the shipped weights, whatever their scale
    starts = torch.tensor([[300.0, 300.0], [-150.0, 260.0], [-205.0, -385.0], [600.0, -600.0]])
    env = make_env(
        scenario, cfg, num_envs=4, smart_heading=False, initial_heading=-90.0, max_steps=3, reward_terms=reward_terms
    )
    td = env.reset(TensorDict({"start": starts}, [4]))
    distance = None
    if cfg.get("w4"):  # the navigation potential's D from the tangent graph (an independent construction)
        from pathrl.baselines import TangentGraph
        from pathrl.build import make_scenario
        from pathrl.config import compose

        graph = TangentGraph(make_scenario(compose([f"scenario={scenario}"])))

        def distance(p):
            return graph.query(list(p)).length

    c = dict(
        w1=cfg["w1"],
        w2=cfg["w2"],
        w3=cfg["w3"],
        s1=cfg["S1"],
        s2=cfg["S2"],
        centers=THREE_ZONES if name == "apf_multi" else ONE_ZONE,
        step_penalty=cfg["step_penalty"],
        scale=cfg.get("scale", 1.0),
        shaping_gamma=cfg.get("shaping_gamma"),
        w4=cfg.get("w4", 0.0),
        distance=distance,
        **TERMINAL,
    )
    # float32 positions and distances of ~500 units: a few 1e-4 units in D, times w4 and the scale
    tol = 1e-3 * c["scale"] * (1.0 + c["w4"])
    actions = [0.1, -0.3, 0.2]  # -0.3 is beyond the 15 deg bound: the env clamps it
    outcomes = []
    for a in actions:
        p0 = td["observation"][:, :2].tolist()
        td["action"] = torch.full((4, 1), a)
        td = env.step(td)
        nxt = td["next"]
        p1 = nxt["observation"][:, :2].tolist()
        a_used = max(-math.radians(15), min(math.radians(15), a))
        for i in range(4):
            ref = ref_terms(name, p0[i], p1[i], a_used, int(nxt["outcome"][i]), **c)
            assert nxt["reward"][i, 0].item() == pytest.approx(sum(ref.values()), rel=1e-4, abs=tol)
            if reward_terms:
                for key, value in ref.items():
                    assert nxt["terms", key][i].item() == pytest.approx(value, rel=1e-4, abs=tol)
        outcomes.append(nxt["outcome"].tolist())
        td = nxt.clone()
    # row 2 starts 15 above the goal and reaches it at once; the others time out at step 3
    assert outcomes[0] == [Outcome.RUNNING, Outcome.RUNNING, Outcome.SUCCESS, Outcome.RUNNING]
    assert outcomes[2][:2] + outcomes[2][3:] == [Outcome.TIMEOUT] * 3


@pytest.mark.parametrize("name", sorted(CASES))
@pytest.mark.parametrize("centers", [None, []], ids=["zones", "no_zones"])
def test_cached_potentials_give_the_same_reward(name, centers):
    """The env's fast path, u(P_{t+1}) - v(P_t) from APFReward.potentials, equals the reference call."""
    c = CASES[name]
    r = APFReward(
        name,
        c["w1"],
        c["w2"],
        c["w3"],
        c["s1"],
        c["s2"],
        goal=GOAL,
        centers=c["centers"] if centers is None else centers,
        **dict(TERMINAL, scale=0.5),
    )
    gen = torch.Generator().manual_seed(0)
    p0 = (torch.rand(500, 2, generator=gen) - 0.5) * 1400
    p1 = p0 + 10 * torch.randn(500, 2, generator=gen)
    a = (torch.rand(500, generator=gen) - 0.5) * 0.5
    outcome = torch.randint(0, 5, (500,), generator=gen)
    u1, _ = r.potentials(p1[:, 0].contiguous(), p1[:, 1].contiguous())
    _, v0 = r.potentials(p0[:, 0].contiguous(), p0[:, 1].contiguous())
    fast = r.from_potentials(u1, v0, a, outcome)
    assert torch.allclose(fast, r(p0, p1, a, outcome), rtol=1e-5, atol=2e-3)


def test_the_navigation_distance_is_the_exact_shortest_path_around_one_zone():
    """``APFReward.navigation_distance`` (the w4 potential) against the tangent graph (SPEC section 8), an
    independent construction: equal around one zone, a lower bound around three."""
    from pathrl.baselines import TangentGraph
    from pathrl.build import make_reward, make_scenario
    from pathrl.config import compose

    g = torch.Generator().manual_seed(5)
    pts = torch.rand(400, 2, generator=g) * 1000 - 500
    for overrides, exact in ((["reward.w4=1"], True), (["scenario=triple", "reward=apf_multi", "reward.w4=1"], False)):
        cfg = compose(overrides)
        scenario = make_scenario(cfg)
        reward = make_reward(cfg, scenario)
        p = pts[~scenario.inside_zone(pts)][:150]
        d = reward.navigation_distance(p[:, 0].contiguous(), p[:, 1].contiguous())
        graph = TangentGraph(scenario)
        ref = torch.tensor([graph.query(q.tolist()).length for q in p])
        if exact:
            assert torch.allclose(d, ref, rtol=1e-5, atol=1e-2)
        else:
            assert bool((d <= ref * (1 + 1e-5) + 1e-2).all())
            assert bool(((d - ref).abs() < 1e-2).float().mean() > 0.5)  # exact where one zone is in the way


def test_the_navigation_term_is_potential_based():
    """With shaping_gamma = 1 the navigation term of a path telescopes to w4 (D(start) - D(end))."""
    r = APFReward(
        "apf_delta",
        0.0,
        0.0,
        0.0,
        [[57600, 100], [100, 57600]],
        [[57100, 100], [100, 57100]],
        goal=[-200.0, -400.0],
        centers=[[0.0, 0.0]],
        radii=[240.0],
        w4=2.0,
        shaping_gamma=1.0,
        step_penalty=0.0,
    )
    path = torch.tensor([[400.0, 300.0], [380.0, 250.0], [300.0, -260.0], [0.0, -300.0], [-150.0, -390.0]])
    code = torch.zeros(len(path) - 1, dtype=torch.long)
    total = r(path[:-1], path[1:], torch.zeros(len(path) - 1), code).sum()
    d = r.navigation_distance(path[:, 0].contiguous(), path[:, 1].contiguous())
    assert float(total) == pytest.approx(2.0 * float(d[0] - d[-1]), rel=1e-5)
    # and the env's fast path gives the same reward as the reference terms
    u1, _ = r.potentials(path[1:, 0].contiguous(), path[1:, 1].contiguous())
    _, v0 = r.potentials(path[:-1, 0].contiguous(), path[:-1, 1].contiguous())
    fast = r.from_potentials(u1, v0, torch.zeros(len(path) - 1), code)
    assert torch.allclose(fast, r(path[:-1], path[1:], torch.zeros(len(path) - 1), code), atol=1e-3)
