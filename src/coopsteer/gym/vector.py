"""N participants stepped in one compiled call: a :class:`gymnasium.vector.VectorEnv`.

Every environment's state and params records sit in one array each and its buffers in padded
stacks (:class:`coopsteer.gym.env.Slots`); ``step`` runs one decision period of all of them in
one call of :func:`coopsteer.gym.loop.run_periods`. Autoreset follows Gymnasium's default
(``NEXT_STEP``): the step after an episode ended resets that environment, returns its first
observation with reward 0, and ignores its action.
"""

from __future__ import annotations

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from coopsteer.gym import loop
from coopsteer.gym.env import WEIGHT, Episodes, Slots

JUST_RESET = -1


class SharedSteeringVectorEnv(VectorEnv):
    """``num_envs`` virtual participants, each with its own episode (see docs/gym.md).

    Parameters
    ----------
    num_envs : int
        Number of environments.
    render_mode : str, optional
        Not supported (None); render one :class:`~coopsteer.gym.env.SharedSteeringEnv` instead.
    **options
        ``scenario``, ``action_mode``, ``decision_period_s``, ``max_episode_s``, ``settings``, as for
        :class:`coopsteer.gym.env.SharedSteeringEnv`.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, num_envs=8, render_mode=None, **options):
        self.num_envs = int(num_envs)
        self.episodes = Episodes(**options)
        self.single_observation_space, self.single_action_space = self.episodes.spaces()
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.render_mode = render_mode
        self.slots = Slots(self.num_envs)
        self._rngs = [seeding.np_random()[0] for _ in range(self.num_envs)]
        self._started = False
        self._every = np.ones(self.num_envs, bool)  # the info mask: every environment has every key
        self.plant_steps = 0

    def reset(self, *, seed=None, options=None):
        """Reset every environment; ``seed`` (int) seeds environment i with seed + i."""
        if seed is not None:
            seeds = seed if isinstance(seed, list | tuple) else [seed + i for i in range(self.num_envs)]
            self._rngs = [seeding.np_random(s)[0] for s in seeds]
        for i in range(self.num_envs):
            self.episodes.load(self.slots, i, self._rngs[i])
        slots = self.slots
        slots.ends[:], slots.terms[:] = loop.RUNNING, 0.0
        self._started = True
        slots.observe()
        return slots.obs.astype(np.float32), self._infos()

    def step(self, actions):
        """One decision period of every environment (actions clipped; NaN: zero torque, a fault)."""
        if not self._started:
            raise RuntimeError("call reset() before step()")
        a = np.asarray(actions, dtype=float).reshape(self.num_envs, -1)
        slots = self.slots
        slots.actions[:, : a.shape[1]] = a[:, :2]
        ended = slots.ends != loop.RUNNING
        for i in np.flatnonzero(ended):
            self.episodes.load(slots, i, self._rngs[i])
        slots.ends[ended] = JUST_RESET
        self.plant_steps += slots.run(self.episodes.n_steps)
        if ended.any():
            slots.observe()
            slots.terms[ended] = 0.0
        rewards = self.episodes.reward(slots.terms, slots.ends, self.episodes.remaining(slots))
        rewards[ended] = 0.0
        slots.ends[ended] = loop.RUNNING
        ends = slots.ends
        terminated = (ends >= loop.SCENARIO_END) & (ends <= loop.DEPARTURE)
        return slots.obs.astype(np.float32), rewards, terminated, ends == loop.TIME_LIMIT, self._infos()

    def _infos(self) -> dict:
        """The reward's weighted parts and the end code per environment, each with its mask."""
        infos = {f"reward_{t}": -WEIGHT[j] * self.slots.terms[:, j] for j, t in enumerate(loop.TERMS)}
        infos["end"] = self.slots.ends.copy()
        infos["fault"] = self.slots.states["assist"]["external"]["nan"].astype(bool)
        infos.update({f"_{k}": self._every for k in list(infos)})
        return infos
