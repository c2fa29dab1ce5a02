"""A run carries its model's prepared description: a worker rebuilds the same model from the text alone."""

import numpy as np
import pytest

from npc_ga.sim.robot.model import ModelConfig, RobotModel, carried

from .conftest import G1, HUMAN

ARMS = r"(waist|left_shoulder|right_shoulder|left_elbow|right_elbow|left_wrist|right_wrist).*"


@pytest.mark.parametrize(
    ("config", "dofs"),
    [(ModelConfig(), 29), (ModelConfig(urdf=HUMAN), 42), (ModelConfig(urdf=G1, lock=(ARMS,)), 18)],
)
def test_a_carried_description_rebuilds_the_same_model_with_no_file(config, dofs):
    carried_config, model = carried(config)
    assert carried_config.text == model.text
    # the file it names does not exist: only the text is read
    if not config.builtin:
        carried_config = carried_config.replace(urdf="package://example-robot-data/robots/none/missing.urdf")
    again = RobotModel(carried_config)
    assert again.num_dofs == model.num_dofs == dofs
    assert again.sim_text == model.sim_text and again.text == model.text
    assert again.map.to_dict() == model.map.to_dict() and again.masses == model.masses
    assert np.array_equal(again.standing_positions, model.standing_positions)
    # frames welded into their parents are gone from the text; those weighed stay frames
    weighed = [f.link for f in model.frames if f.action == "weighted"]
    assert [f.link for f in again.frames if f.action == "weighted"] == weighed
    assert again.locked == model.locked


def test_a_carried_text_that_is_no_description_is_refused_by_name():
    with pytest.raises(Exception, match="model.text"):
        ModelConfig(urdf=G1, text="   ")
