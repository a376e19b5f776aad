"""The teaching view shows the model's own data: the base trajectories it was fitted on and psi of them."""

import numpy as np
import pytest

from app.teaching.main import default_demos
from app.teaching.tangent_space import teaching_data
from app.teaching.training import default_skill_factory, prepare_demos
from sdsrm import SDSRM
from sdsrm.manifolds import Euclidean
from sdsrm.model import NotFittedError


@pytest.fixture(scope="module")
def trained():
    demos = default_demos()
    pos, ori, dt = prepare_demos(demos)
    skill = default_skill_factory(n_components=10, seed=0).fit(pos, ori, dt)  # the app's default
    return skill, pos, ori, dt


@pytest.mark.parametrize("part", ["position", "orientation"])
def test_the_view_shows_the_fitted_base_flow_and_its_image_on_the_demos(trained, part):
    skill, pos, ori, dt = trained
    data = teaching_data(skill, part, pos, ori, dt)
    model = data.model
    for c, a, b in zip(data.demos, data.base, data.mapped):
        # the exact flow of the base system, as fit builds it: a_l = exp(-k dt l) a_0
        np.testing.assert_allclose(a, c[0] * np.exp(-model.gain_ * dt * np.arange(len(c)))[:, None], rtol=1e-12)
        np.testing.assert_allclose(a, model.base_trajectory(c[0], len(c)), rtol=1e-12)
        # psi of the base trajectories lies close to the demonstration it was fitted on
        spread = np.max(np.linalg.norm(c, axis=1))
        assert np.sqrt(np.mean(np.sum((b - c) ** 2, axis=1))) < 0.1 * spread


def test_negated_orientation_demos_give_the_same_view(trained):
    skill, pos, ori, dt = trained
    same = teaching_data(skill, "orientation", pos, ori, dt)
    flipped = teaching_data(skill, "orientation", pos, [-q for q in ori], dt)
    for x, y in zip(same.demos, flipped.demos):
        np.testing.assert_allclose(x, y, atol=1e-12)


def test_base_trajectory_needs_a_fitted_model():
    with pytest.raises(NotFittedError):
        SDSRM(Euclidean(2), 2).base_trajectory(np.ones(2), 5)
