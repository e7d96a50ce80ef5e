"""The one Params <-> FMU start-values translation and the one list of rolling-model codes."""

from __future__ import annotations

import random

import pytest

from maggibot.core.model import STATE_NAMES
from maggibot.core.params import REAL_NAMES, ROLLING_MODELS, ParameterError, Params
from maggibot.core.variables import (
    BY_NAME,
    PARAMETERS,
    ROLLING_BY_CODE,
    ROLLING_CODES,
    params_from_values,
    start_values,
)


def _random_params(seed: int) -> Params:
    rng = random.Random(seed)
    base = Params()
    values = {n: float(getattr(base, n)) * rng.uniform(0.7, 1.3) for n in REAL_NAMES}
    return Params(rolling_model=rng.choice(ROLLING_MODELS), **values)  # type: ignore[arg-type]


@pytest.mark.parametrize("seed", [1, 2, 3, 4])
def test_round_trip_gives_the_same_params(seed: int) -> None:
    p = _random_params(seed)
    values = start_values(p, [0.1 * k for k in range(len(STATE_NAMES))])
    assert params_from_values(values) == p


def test_start_values_cover_every_fmu_parameter_with_its_type() -> None:
    values = start_values(Params(), [0.0] * len(STATE_NAMES))
    assert set(values) == {v.name for v in PARAMETERS}
    for name, value in values.items():
        assert isinstance(value, int if BY_NAME[name].type == "Integer" else float), name
    assert set(start_values(Params())) == {*REAL_NAMES, "rolling_model"}  # no x0: the model only
    assert start_values(Params(rolling_model="smooth"))["rolling_model"] == ROLLING_CODES["smooth"]


def test_x0_of_the_wrong_length_is_refused() -> None:
    with pytest.raises(ParameterError, match="x0: 3 values, need 7"):
        start_values(Params(), [0.0, 0.0, 0.0])


def test_rolling_codes_are_the_positions_in_the_one_list() -> None:
    assert tuple(ROLLING_CODES) == ROLLING_MODELS
    assert [ROLLING_BY_CODE[ROLLING_CODES[n]] for n in ROLLING_MODELS] == list(ROLLING_MODELS)


@pytest.mark.parametrize("code", [-1, 2, 7])
def test_unknown_rolling_code_is_refused_by_name(code: int) -> None:
    values = start_values(Params())
    values["rolling_model"] = code
    with pytest.raises(ParameterError, match=rf"rolling_model={code}: must be 0 \(paper\) or 1 \(smooth\)"):
        params_from_values(values)


def test_reverse_validates_like_params() -> None:
    values = start_values(Params())
    values["m4"] = -1.0
    with pytest.raises(ParameterError, match=r"m4=-1\.0 kg: must be > 0"):
        params_from_values(values)


def test_overflowing_parameter_is_a_parameter_error() -> None:
    with pytest.raises(ParameterError, match="overflows"):
        Params(l2=1e200)
    with pytest.raises(ParameterError, match=r"N1\*f1 = inf N\.m"):
        Params(N1=1e308, f1=1e308)
