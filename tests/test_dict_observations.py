"""Dict observations (an image and a vector): the layout, ctco's agents on them, SB3 on ours."""

import os

import gymnasium
import numpy as np
import pytest

import ctco
from ctco.core.observations import ObservationLayout

needs_rendering = pytest.mark.skipif(
    os.environ.get("MUJOCO_GL") == "disable", reason="no offscreen OpenGL (EGL or OSMesa)"
)
SIDE = 16


def camera_space():
    return gymnasium.spaces.Box(0, 255, (SIDE, SIDE, 3), np.uint8)


class Lamp(gymnasium.Env):
    """A cart on a line seen by a camera: the image's red column marks the position; the
    reward rate is -|x|. Its state is a numpy array (TimedEnv can checkpoint it)."""

    observation_space = gymnasium.spaces.Dict(
        {
            "velocity": gymnasium.spaces.Box(-np.inf, np.inf, (1,), np.float32),
            "camera": camera_space(),
        }
    )
    action_space = gymnasium.spaces.Box(-1.0, 1.0, (1,), np.float32)
    dt = 0.05

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.state = np.array([self.np_random.uniform(-1, 1), 0.0])
        return self._observation(), {}

    def step(self, action):
        x, v = self.state
        v = v + self.dt * float(action[0])
        self.state = np.array([np.clip(x + self.dt * v, -1, 1), v])
        return self._observation(), -abs(self.state[0]), False, False, {}

    def _observation(self):
        image = np.zeros((SIDE, SIDE, 3), np.uint8)
        column = round((self.state[0] + 1) / 2 * (SIDE - 1))
        image[:, column, 0] = 255
        image[:, :, 2] = 40
        return {"camera": image, "velocity": np.array([self.state[1]], np.float32)}


# ------------------------------------------------------------------------------- the layout
def test_the_layout_puts_the_image_first_then_the_other_keys_in_order():
    space = gymnasium.spaces.Dict(
        {
            "a_vector": gymnasium.spaces.Box(-1, 1, (2,)),
            "camera": camera_space(),
            "z_matrix": gymnasium.spaces.Box(-1, 1, (2, 2)),
        }
    )
    layout = ObservationLayout.of(space)
    assert layout.image_shape == (SIDE, SIDE, 3) and layout.size == SIDE * SIDE * 3 + 2 + 4
    obs = space.sample()
    flat = layout.flatten(obs)
    expected = np.concatenate(
        [obs["camera"].ravel(), obs["a_vector"], obs["z_matrix"].ravel()]
    ).astype(np.float64)
    np.testing.assert_array_equal(flat, expected)
    np.testing.assert_array_equal(layout.flatten(flat), flat)  # flat passes through
    assert layout.batch_size(obs) is None
    stacked = {k: np.stack([v, v, v]) for k, v in obs.items()}
    assert layout.batch_size(stacked) == 3
    np.testing.assert_array_equal(layout.flatten_batch(stacked, 3), np.stack([flat] * 3))


def test_a_box_layout_flattens_an_image_and_a_vector():
    assert ObservationLayout.of(camera_space()).image_shape == (SIDE, SIDE, 3)
    vector = ObservationLayout.of(gymnasium.spaces.Box(-1, 1, (5,)))
    assert vector.image_shape is None and vector.size == 5
    assert vector.batch_size(np.zeros((4, 5))) == 4 and vector.batch_size(np.zeros(5)) is None


def test_observations_the_agents_cannot_read_are_refused_by_name():
    two = gymnasium.spaces.Dict({"left": camera_space(), "right": camera_space()})
    with pytest.raises(ValueError, match=r"task: ctco's agents read at most one image .*'left'"):
        ObservationLayout.of(two, "task")
    nested = gymnasium.spaces.Dict({"mode": gymnasium.spaces.Discrete(2)})
    with pytest.raises(ValueError, match=r"key 'mode' must be a Box, got Discrete"):
        ObservationLayout.of(nested)
    layout = ObservationLayout.of(Lamp.observation_space)
    with pytest.raises(ValueError, match=r"lacks the keys \['velocity'\]"):
        layout.flatten({"camera": np.zeros((SIDE, SIDE, 3))})
    with pytest.raises(ValueError, match=r"must have 769 entries \(camera: 16x16x3, velocity: 1\)"):
        layout.flatten(np.zeros(5))


# ------------------------------------------------------------------------ ctco's agents on it
TINY = {
    "hidden": (16, 16),
    "batch_size": 4,
    "encoder_channels": 4,
    "encoder_layers": 2,
    "update_rate": 5.0,
    "learning_starts": 0.5,
}


@pytest.mark.parametrize("name", ["CTCO", "SAC", "FiGAR"])
def test_agents_learn_from_a_users_dict_env_with_the_image_through_the_encoder(name):
    agent = getattr(ctco, name)(ctco.TimedEnv(Lamp(), episode_seconds=2.0, seed=3), **TINY)
    assert agent.image_shape == (SIDE, SIDE, 3) and agent.obs_dim == SIDE * SIDE * 3 + 1
    agent.learn(4.0, eval_every=None, progress=False)
    assert agent.updates[0] > 5
    # the first frame stored is the first image the env showed, as uint8
    first, _ = ctco.TimedEnv(Lamp(), seed=3).reset()
    np.testing.assert_array_equal(agent.replay.frames[0, 0], first["camera"])
    assert agent.replay.frames.dtype == np.uint8
    # predict: a dict, the same observation flat, and a stack of three (a vectorized env's)
    action, _ = agent.predict(first, deterministic=True)
    flat = ObservationLayout.of(Lamp.observation_space).flatten(first)
    again, _ = agent.predict(flat, deterministic=True)
    np.testing.assert_array_equal(action, again)
    stacked = {k: np.stack([v] * 3) for k, v in first.items()}
    actions, states = agent.predict(stacked, deterministic=True)
    assert actions.shape == (3, 1) and len(states) == 3
    np.testing.assert_allclose(actions[0], action)
    with pytest.raises(ValueError, match=r"Lamp: the observation lacks the keys \['camera'\]"):
        agent.predict({"velocity": np.zeros(1)})


@needs_rendering
def test_ctco_trains_on_the_visual_reachers_dict_observations():
    obs, _ = ctco.make("visual_reacher", hz=25, seed=0).reset()
    assert set(obs) == {"image", "proprio"} and obs["image"].dtype == np.uint8
    agent = ctco.CTCO(ctco.make("visual_reacher", hz=25, seed=0), **{**TINY, "update_rate": 2.0})
    agent.learn(2.0, eval_every=None, progress=False)
    np.testing.assert_array_equal(agent.replay.frames[0, 0], obs["image"])
    decision = agent.predict_option(obs)
    assert decision.actions.shape[1] == 7


# --------------------------------------------------------------------- other libraries on ours
@needs_rendering
def test_stable_baselines3s_multi_input_sac_runs_on_the_visual_reacher():
    sb3 = pytest.importorskip("stable_baselines3")
    import torch

    torch.set_num_threads(1)  # torch's default thread pool fights the other test workers
    env = ctco.make("visual_reacher", hz=25, seed=0)
    model = sb3.SAC(
        "MultiInputPolicy",
        env,
        buffer_size=400,
        learning_starts=100,
        batch_size=16,
        policy_kwargs={"net_arch": [32, 32]},
        seed=0,
    )
    model.learn(300)
    assert model.num_timesteps == 300
    images = model.replay_buffer.observations["image"][:300]
    assert images.dtype == np.uint8 and images.shape[1:] == (1, 3, 60, 80)  # SB3 puts C first
    proprio = model.replay_buffer.observations["proprio"][:300, 0]
    assert proprio.shape == (300, 14) and np.abs(proprio[:, 7:]).max() > 0  # the arm moved
    first, _ = ctco.make("visual_reacher", hz=25, seed=0).reset(seed=0)
    np.testing.assert_array_equal(images[0, 0], first["image"].transpose(2, 0, 1))
