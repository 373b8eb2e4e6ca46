import math

import pytest

from pursuit_env import GameParams


def test_defaults_are_the_papers_section6_values():
    p = GameParams()
    assert (p.v_pursuer, p.v_evader, p.b, p.l) == (1.0, 0.5, 1.0, 1.0)
    assert p.rho_v == 0.5 and p.rho_d == 1.0
    assert p.S == pytest.approx(math.pi / 3)
    assert p.omega_max == 1.0 and p.y_c == 2.0


def test_lemma1_point_lies_on_the_barrier_at_its_end():
    p = GameParams(v_pursuer=1.3, v_evader=0.4, b=0.7, l=1.1)
    tau = p.barrier_end_retro_time
    # Eq. 5 at the end of the barrier, tau = b cos S / (Vp sin S).
    x = -tau * p.v_evader * math.sin(p.S) + p.l * math.sin(p.S)
    y = -tau * p.v_evader * math.cos(p.S) + p.v_pursuer * tau + p.l * math.cos(p.S)
    assert p.lemma1_point == pytest.approx((x, y))
    assert p.phi_ts == pytest.approx(math.atan2(x, y))


@pytest.mark.parametrize(
    ("kwargs", "culprit"),
    [
        ({"v_evader": 1.0}, "v_evader"),
        ({"v_evader": 2.0}, "v_evader"),
        ({"l": 0.5}, "l"),
        ({"b": -1.0}, "b"),
        ({"v_pursuer": float("nan")}, "v_pursuer"),
        ({"l": float("inf")}, "l"),
        ({"v_evader": 0.0}, "v_evader"),
    ],
)
def test_impossible_parameters_name_the_culprit(kwargs, culprit):
    with pytest.raises(ValueError, match=culprit):
        GameParams(**kwargs)


def test_non_numbers_are_rejected():
    with pytest.raises(TypeError, match="b"):
        GameParams(b="1")


def test_frozen():
    with pytest.raises(AttributeError):
        GameParams().b = 2.0


def test_numpy_scalars_are_real_numbers_stored_as_floats():
    import numpy as np

    p = GameParams(v_pursuer=np.float32(1.5), v_evader=np.int64(1), b=np.float64(0.5), l=np.int32(1))
    assert (p.v_pursuer, p.v_evader, p.b, p.l) == (1.5, 1.0, 0.5, 1.0)
    assert all(type(v) is float for v in (p.v_pursuer, p.v_evader, p.b, p.l))
    assert p == GameParams(1.5, 1.0, 0.5, 1.0) and hash(p) == hash(GameParams(1.5, 1.0, 0.5, 1.0))
    with pytest.raises(TypeError, match="v_evader"):
        GameParams(v_evader=np.bool_(True))
    with pytest.raises(TypeError, match="b"):
        GameParams(b=1 + 0j)


def sliding_closing_rate(p, y):
    """How fast the US's sliding mode closes at (0, y): Vp - Ve sqrt(1 + b^2/y^2) (the evader's best escape)."""
    return p.v_pursuer - p.v_evader * math.sqrt(1 + (p.b / y) ** 2)


@pytest.mark.parametrize("rho", [0.1, 0.5, 0.75, 0.786, 0.7862, 0.85, 0.98])
@pytest.mark.parametrize("rho_d", [0.01, 0.5, 1.0])
def test_closed_form_domain_is_where_the_us_closes_from_y_c(rho, rho_d):
    p = GameParams(v_pursuer=1.3, v_evader=1.3 * rho, b=rho_d * 0.8, l=0.8)
    # y* is the root of the closing rate; the domain is y* < y_c; and the three equivalent forms of it.
    assert sliding_closing_rate(p, p.sliding_limit) == pytest.approx(0.0, abs=1e-12)
    assert sliding_closing_rate(p, 1.001 * p.sliding_limit) > 0 > sliding_closing_rate(p, 0.999 * p.sliding_limit)
    assert p.closed_form_value == (sliding_closing_rate(p, p.y_c) > 0)
    assert p.closed_form_value == (p.rho_v**2 * (1 + p.rho_v**2 * p.rho_d**2) < 1)
    assert p.closed_form_value == (p.tributary_angle < p.S)  # Lemma 8's tributary below the BUP
    assert p.closed_form_value == (p.lemma1_point[0] > 0)  # the barrier ends before the y-axis (Lemma 5)


def test_the_issues_fast_evader_is_outside_the_domain():
    assert GameParams().closed_form_value
    p = GameParams(v_evader=0.85)
    assert not p.closed_form_value
    assert p.y_c < 1.5 < p.sliding_limit  # (0, 1.5): the sliding mode cannot close in there
