"""The straight path, Beta time law, Euler steps and classifier-free guidance."""

import numpy as np
import pytest
import torch

from seededgrasp.errors import SeededGraspError
from seededgrasp.flow import (
    euler_solve,
    guided_velocity,
    interpolate,
    num_steps,
    sample_time,
    target_velocity,
)


def test_path_endpoints_and_velocity():
    g = torch.Generator().manual_seed(0)
    x0, x1 = torch.randn(4, 22, generator=g), torch.randn(4, 22, generator=g)
    torch.testing.assert_close(interpolate(x0, x1, torch.zeros(4)), x0)
    torch.testing.assert_close(interpolate(x0, x1, torch.ones(4)), x1)
    t = torch.tensor([0.1, 0.5, 0.7, 0.9])
    xt = interpolate(x0, x1, t)
    torch.testing.assert_close(xt, x0 + t[:, None] * target_velocity(x0, x1))


def test_beta_time_distribution():
    t = sample_time(np.random.default_rng(0), 40_000, 1.5, 1.0)
    assert t.min() >= 0 and t.max() <= 1
    assert t.mean() == pytest.approx(1.5 / 2.5, abs=0.005)  # Beta mean a / (a + b)
    assert (t > 0.5).mean() > 0.6  # biased toward t -> 1
    with pytest.raises(SeededGraspError):
        sample_time(np.random.default_rng(0), 3, 0.0, 1.0)


def test_sampler_takes_exactly_five_steps_and_integrates_exactly():
    calls = []

    def velocity(x, t):
        calls.append(float(t[0]))
        return torch.ones_like(x) * 2.0

    x0 = torch.zeros(3, 22)
    x1 = euler_solve(velocity, x0, step=0.2)
    assert len(calls) == 5 and num_steps(0.2) == 5
    np.testing.assert_allclose(calls, [0.0, 0.2, 0.4, 0.6, 0.8], atol=1e-6)
    torch.testing.assert_close(x1, torch.full((3, 22), 2.0))


def test_euler_on_linear_field_matches_closed_form():
    # dx/dt = -x, Euler with h = 0.2: x_5 = (1 - 0.2)^5 x_0
    x = euler_solve(lambda x, t: -x, torch.ones(2, 3, dtype=torch.float64), step=0.2)
    torch.testing.assert_close(x, torch.full((2, 3), 0.8**5, dtype=torch.float64))


def test_step_must_divide_the_interval():
    with pytest.raises(SeededGraspError, match="whole steps"):
        num_steps(0.3)


def test_guidance_one_is_the_conditional_field():
    g = torch.Generator().manual_seed(1)
    vc, vu = torch.randn(5, 22, generator=g), torch.randn(5, 22, generator=g)
    torch.testing.assert_close(guided_velocity(vc, vu, 1.0), vc)
    torch.testing.assert_close(guided_velocity(vc, vu, 0.0), vu)
    torch.testing.assert_close(guided_velocity(vc, vu, 1.1), vc + 0.1 * (vc - vu))
