import math

import pytest

from lutgen import LipParams


def test_defaults_are_the_papers_setup():
    P = LipParams()
    assert (P.z_c, P.g, P.T_sd, P.v_d) == (1.0, 9.81, 0.8, 1.0)
    assert (P.T_min, P.T_max, P.L_max) == (0.6, 2.0, 0.5)
    assert P.W1 == (1.0, 1.0) and P.W2 == (1.0, 1.0) and P.Q is None and P.Q_eff == P.W2
    assert P.T_c == pytest.approx(math.sqrt(1 / 9.81))
    # docs/paper.md (eq. Xd): x_d = (0.271, 1.0), the paper's (0.27, 1.00)
    assert P.x_d[0] == pytest.approx(0.271, abs=5e-4) and P.x_d[1] == 1.0


def test_x_d_is_eq_Xd():
    P = LipParams(z_c=0.8, T_sd=0.5, v_d=0.7)
    Cd, Sd = math.cosh(P.T_sd / P.T_c), math.sinh(P.T_sd / P.T_c)
    assert P.x_d[0] == pytest.approx(P.T_c * Sd / (1 + Cd) * 0.7, rel=1e-14)


def test_immutable_and_roundtrip():
    P = LipParams(W1=(10, 1), Q=(2.0, 3.0))
    with pytest.raises(AttributeError):
        P.z_c = 2.0  # type: ignore[misc]
    assert LipParams.from_dict(P.to_dict()) == P
    assert hash(P) == hash(LipParams.from_dict(P.to_dict()))


def test_fixed_duration_allowed():
    P = LipParams(T_min=0.8, T_max=0.8)
    assert P.T_min == P.T_max


@pytest.mark.parametrize(
    "kwargs, words",
    [
        ({"z_c": 0.0}, "z_c must be > 0"),
        ({"z_c": -1.0}, "z_c must be > 0"),
        ({"g": 0.0}, "g must be > 0"),
        ({"T_min": 0.0}, "T_min must be > 0"),
        ({"T_min": 2.5}, "T_min must be <= T_max"),
        ({"T_sd": -0.1}, "T_sd must be > 0"),
        ({"L_max": 0.0}, "L_max must be > 0"),
        ({"z_c": float("nan")}, "z_c must be finite"),
        ({"T_max": float("inf")}, "T_max must be finite"),
        ({"v_d": "fast"}, "v_d must be a number"),
        ({"g": True}, "g must be a number"),
        ({"W1": (-1.0, 1.0)}, "W1 must be non-negative"),
        ({"W2": (0.0, 0.0)}, "W2 must not be all zero"),
        ({"Q": (0.0, 0.0)}, "Q must not be all zero"),
        ({"W1": (1.0,)}, "W1 must have exactly 2 entries"),
        ({"W2": "ab"}, "W2 must be a pair of numbers"),
        ({"W1": (1.0, float("nan"))}, "W1 must be finite"),
    ],
)
def test_bad_params_name_the_argument(kwargs, words):
    with pytest.raises(ValueError, match=words):
        LipParams(**kwargs)


def test_from_dict_rejects_unknown_keys():
    with pytest.raises(ValueError, match="unknown parameter"):
        LipParams.from_dict({"z_c": 1.0, "zc": 2.0})
