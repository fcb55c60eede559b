"""A Stable-Baselines3 policy written as a coopsteer policy file (the ``.npz`` of docs/gym.md)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from coopsteer.assist.policy import ACTIVATIONS, PolicyError, load_policy, save_policy


def _numpy(tensor) -> np.ndarray:
    """A torch tensor (or an array) as a float64 numpy array."""
    if hasattr(tensor, "detach"):
        tensor = tensor.detach().cpu().numpy()
    return np.asarray(tensor, dtype=float)


def sb3_layers(state: dict) -> list[tuple[np.ndarray, np.ndarray]]:
    """The actor's layers ``(W, b)`` of an SB3 ``ActorCriticPolicy`` state dict, input first.

    Parameters
    ----------
    state : dict
        ``policy.state_dict()``: ``mlp_extractor.policy_net.<k>.weight`` / ``.bias`` of the hidden
        layers and ``action_net.weight`` / ``.bias`` of the output layer.

    Returns
    -------
    list of (ndarray, ndarray)
        The hidden layers in order, then the action layer.
    """
    prefix = "mlp_extractor.policy_net."
    hidden = sorted({int(k[len(prefix) :].split(".")[0]) for k in state if k.startswith(prefix)})
    layers = [(_numpy(state[f"{prefix}{k}.weight"]), _numpy(state[f"{prefix}{k}.bias"])) for k in hidden]
    if "action_net.weight" not in state:
        raise PolicyError("the SB3 policy has no action_net; export a PPO or A2C MlpPolicy")
    return [*layers, (_numpy(state["action_net.weight"]), _numpy(state["action_net.bias"]))]


def export_sb3(model, path, decision_period_s: float = 0.01, obs_rms=None, clip_obs: float = 10.0) -> Path:
    """Write the deterministic actor of an SB3 PPO/A2C ``MlpPolicy`` as a coopsteer policy file.

    Parameters
    ----------
    model : stable_baselines3 model
        Trained on a coopsteer environment (:mod:`coopsteer.gym`); its action space gives the
        action mode (1 output: torque, 2: gain and target lane).
    path : str or Path
        The ``.npz`` to write.
    decision_period_s : float
        The environment's decision period [s].
    obs_rms : object, optional
        ``VecNormalize.obs_rms`` (``mean``, ``var``) when the observations were normalised; the file
        then holds mean and std = sqrt(var + 1e-8), and ``clip_obs``.
    clip_obs : float
        Bound of the normalised observation (VecNormalize's ``clip_obs``).

    Returns
    -------
    Path
        The file, read back and checked (:func:`coopsteer.assist.policy.load_policy`).
    """
    policy = model.policy
    activation = getattr(policy, "activation_fn", None)
    name = getattr(activation, "__name__", "").lower()
    if name not in ACTIVATIONS:
        raise PolicyError(f"activation {name or activation!r} is not supported; use tanh or relu")
    layers = sb3_layers(policy.state_dict())
    mode = "torque" if layers[-1][0].shape[0] == 1 else "gain_target"
    mean = std = None
    if obs_rms is not None:
        mean, std = np.asarray(obs_rms.mean, float), np.sqrt(np.asarray(obs_rms.var, float) + 1e-8)
    out = save_policy(path, layers, name, mode, mean, std, clip_obs, decision_period_s)
    load_policy(out)
    return out
