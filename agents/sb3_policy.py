"""A trained Stable-Baselines3 model as a :class:`~agents.base.Policy`, with its sidecar files.

Next to ``run/model.zip`` the loader looks for

- ``run/model.json``: ``{"algo": "PPO" | "SAC" | "TD3", "scenario": ..., "residual":
  "classical" | null, "residual_scale": float, ...}`` (optional).  Without it, or without
  ``"algo"``, PPO, SAC and TD3 are tried in turn.  ``"vecnormalize"`` may name the statistics
  file (relative to the zip's directory); ``"config"`` (a scenario dict) or ``"overrides"``
  (a dict of config keys) refine ``"scenario"`` when the loader has to build the scenario;
- ``run/model.vecnormalize.pkl``, else ``run/vecnormalize.pkl``: a pickled
  ``VecNormalize`` (``venv.save(path)``).  Only its observation statistics are used,
  obs -> clip((obs - mean)/sqrt(var + epsilon), +-clip_obs), as ``VecNormalize.normalize_obs``
  does (rewards are not needed to act).

A sidecar that names one of the agent-side action maps tether-gym used to have
(``"action_frame"`` other than ``"env"``, ``"reel_action"`` other than ``"rate"``,
``"reel_frame"`` other than ``"tether"``) is refused with an error naming the field
(:func:`refuse_action_maps`): the maps were removed, since the v2 tasks shape their actions in
the env, and the model would act wrongly without its map.

With ``"residual": "classical"`` the model's action is a correction to the classical
controller's: action = clip(base + residual_scale x model, -1, 1)
(:func:`agents.residual.residual_action`, :class:`agents.classical.ClassicalController`); the
model sees the (normalised) env observation.

A model whose observation is one number short of the scenario's (the agents trained on the
v0 tasks, before the observation gained the halo's unstable-mode coordinate, component
``OBS_HALO_MODE``) is given the observation without that component: the rest of the layout
is unchanged.
"""

from __future__ import annotations

import json
import os
import pickle
from pathlib import Path
from typing import Any

import numpy as np

from tether_gym.agents.base import Policy, policy_sizes, resolve_scenario
from tether_gym.envs.config import ScenarioConfig, load_scenario
from tether_gym.envs.observation import (
    OBS_HALO_MODE,
    OBS_PER_TETHER,
    T_ERR_SCHED,
    T_ERR_TARGET,
    TETHER_BASE,
    observation_size,
)

__all__ = ["ALGORITHMS", "MAP_FIELDS", "NO_MAP", "MappedAgentPolicy", "SB3Policy",
           "acts_on_the_env_alone", "refuse_action_maps", "refuse_plain_loading",
           "sidecar_paths"]

#: The sidecar fields (and training keys) that selected the agent-side action maps, with the
#: value that meant "no map" (null and a missing field mean the same).  The maps were removed:
#: the v2 tasks shape their actions in the env.
NO_MAP = {"action_frame": "env", "reel_action": "rate", "reel_frame": "tether"}
#: :data:`NO_MAP`'s fields and the maps' parameters
MAP_FIELDS = (*NO_MAP, "reel_delta_scale", "reel_delta_inward", "reel_in_pace",
              "reel_differential_scale")

#: What a guarded zip says when loaded with plain ``PPO.load``.
PLAIN_LOAD_MESSAGE = (
    "this tether-gym agent maps its observations or actions outside its network (the "
    "VecNormalize statistics, or a residual on the classical controller, named in its .json "
    "sidecar), so PPO.load alone would act wrongly on gym.make(id).  Load it with "
    "tether_gym.agents.sb3_policy.SB3Policy.load('<path of the .zip>'), which applies them; "
    "its .predict(obs) has SB3's signature.")


class MappedAgentPolicy:
    """The policy class recorded in a guarded zip (:func:`refuse_plain_loading`): SB3's
    ``PPO.load`` builds the policy from it and gets a ``RuntimeError`` naming the call to
    use, instead of a network that silently acts wrongly.  :class:`SB3Policy` loads such a
    zip with the real policy class."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        raise RuntimeError(PLAIN_LOAD_MESSAGE)


def _is_guarded(zip_path: Path) -> bool:
    import zipfile

    with zipfile.ZipFile(zip_path) as z:
        data = json.loads(z.read("data"))
    item = data.get("policy_class")
    return isinstance(item, dict) and item.get("__qualname__") == MappedAgentPolicy.__name__ \
        and item.get("__module__") == MappedAgentPolicy.__module__


def refuse_action_maps(meta: dict[str, Any], where: str | os.PathLike) -> None:
    """Raise ``ValueError`` naming the field if the sidecar ``meta`` (of ``where``) names an
    agent-side action map (:data:`NO_MAP`): tether-gym no longer has them, and the model
    would act wrongly without its map."""
    for key, plain in NO_MAP.items():
        value = meta.get(key)
        if value is not None and value != plain:
            raise ValueError(
                f"{where}: {key} = {value!r}: the model acts through an agent-side action map "
                "that tether-gym no longer has (the maps were removed because the v2 tasks "
                "shape their actions in the env themselves), and it would act wrongly without "
                f"it (allowed: {key} = {plain!r} or absent).  Use the task's v2 agent "
                "(configs/train/ppo_v2.yaml); this model loads only with a tether-gym "
                "checkout from before the removal")


def acts_on_the_env_alone(meta: dict[str, Any], stats_path: Path | None) -> bool:
    """Whether a model with this sidecar ``meta`` acts right as plain ``PPO.load`` returns
    it: no residual and no observation statistics (``stats_path``, its VecNormalize file,
    normalises rewards only or is absent).  A sidecar naming a removed action map raises
    (:func:`refuse_action_maps`)."""
    refuse_action_maps(meta, "the sidecar")
    if meta.get("residual"):
        return False
    return stats_path is None or not SB3Policy._read_vecnormalize(stats_path)


def refuse_plain_loading(zip_path: str | os.PathLike) -> None:
    """Record :class:`MappedAgentPolicy` as the zip's policy class (atomically), so that plain
    ``PPO.load(zip)`` raises instead of returning a model that needs this project's loader.
    The weights are unchanged; :meth:`SB3Policy.load` still loads it."""
    import base64
    import zipfile

    import cloudpickle

    from tether_gym.io import atomic_path

    zip_path = Path(zip_path)
    with zipfile.ZipFile(zip_path) as z:
        members = {info.filename: (info, z.read(info.filename)) for info in z.infolist()}
    data = json.loads(members["data"][1])
    data["policy_class"] = {
        ":type:": str(type(MappedAgentPolicy)),
        ":serialized:": base64.b64encode(cloudpickle.dumps(MappedAgentPolicy)).decode(),
        "__module__": MappedAgentPolicy.__module__,
        "__qualname__": MappedAgentPolicy.__name__,
        "__doc__": MappedAgentPolicy.__doc__}
    members["data"] = (members["data"][0], json.dumps(data, indent=4).encode())
    with atomic_path(zip_path) as tmp, zipfile.ZipFile(tmp, "w") as out:
        for info, payload in members.values():
            out.writestr(info, payload)

#: Algorithms the loader knows, in the order it tries them without a sidecar.
ALGORITHMS = ("PPO", "SAC", "TD3")


def _algorithm(name: str):
    import stable_baselines3 as sb3

    key = str(name).upper()
    if key not in ALGORITHMS:
        raise ValueError(f"unknown algorithm {name!r} in the sidecar JSON: allowed "
                         f"{', '.join(ALGORITHMS)}")
    return getattr(sb3, key)


def _policy_matches(algo: str, model) -> bool:
    """True when the loaded policy is of the algorithm's own family (guards the trial loads)."""
    from stable_baselines3.common.policies import ActorCriticPolicy
    from stable_baselines3.sac.policies import SACPolicy
    from stable_baselines3.td3.policies import TD3Policy

    expected = {"PPO": ActorCriticPolicy, "SAC": SACPolicy, "TD3": TD3Policy}[algo]
    return isinstance(model.policy, expected)


def sidecar_paths(path: str | os.PathLike) -> tuple[Path, Path | None]:
    """(JSON sidecar path, VecNormalize statistics path or None) of a model zip.

    The JSON is ``<stem>.json`` (it may not exist); the statistics are the JSON's
    ``"vecnormalize"`` entry, else ``<stem>.vecnormalize.pkl``, else ``vecnormalize.pkl``
    in the zip's directory, whichever exists first.
    """
    zip_path = Path(path)
    stem = zip_path.name.removesuffix(".zip")
    meta_path = zip_path.with_name(f"{stem}.json")
    candidates = []
    if meta_path.is_file():
        entry = _read_json(meta_path).get("vecnormalize")
        if entry:
            candidates.append(zip_path.parent / str(entry))
    candidates += [zip_path.with_name(f"{stem}.vecnormalize.pkl"),
                   zip_path.with_name("vecnormalize.pkl")]
    stats = next((c for c in candidates if c.is_file()), None)
    return meta_path, stats


def _read_json(path: Path) -> dict[str, Any]:
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"the sidecar {path} is not valid JSON: {exc}") from exc
    if not isinstance(data, dict):
        raise ValueError(f"the sidecar {path} must hold a JSON object, got {type(data).__name__}")
    return data


class SB3Policy(Policy):
    """An SB3 model behind SB3's ``predict``, with observation normalisation and residual mode.

    Build it with :meth:`load`.

    Args:
        model: a loaded PPO, SAC or TD3 model.
        obs_mean, obs_var: VecNormalize's running observation statistics (D,), or None.
        epsilon, clip_obs: VecNormalize's settings.
        base: the policy whose actions the model corrects (residual mode), or None.
        residual_scale: the correction's scale (residual mode).
        cfg: the scenario, if known (sets the expected observation size).
        metadata: the sidecar JSON (empty without one).
        path: where the model came from.
    """

    def __init__(self, model, *, obs_mean: np.ndarray | None = None,
                 obs_var: np.ndarray | None = None, epsilon: float = 1e-8,
                 clip_obs: float = 10.0, base: Policy | None = None,
                 residual_scale: float = 1.0, cfg: ScenarioConfig | None = None,
                 metadata: dict[str, Any] | None = None, path: str | os.PathLike | None = None):
        self.model = model
        self.cfg = cfg  # type: ignore[assignment]
        self.obs_size = int(np.prod(model.observation_space.shape))
        self.action_size = int(np.prod(model.action_space.shape))
        self.n_tethers = cfg.n_tethers if cfg is not None else self.action_size - 3
        #: a model trained on the observation before the unstable-mode coordinate (the v0
        #: agents: 9 + 10 N numbers) sees the observation without that component
        self.legacy_layout = self.obs_size == observation_size(self.n_tethers) - 1
        if cfg is not None:
            want, _ = policy_sizes(cfg)
            if want - self.legacy_layout != self.obs_size:
                raise ValueError(f"the model {path} observes {self.obs_size} numbers but the "
                                 f"{cfg.name!r} scenario has {want} "
                                 f"(N = {cfg.n_tethers}): it was trained on another formation")
        self.obs_mean = None if obs_mean is None else np.asarray(obs_mean, dtype=np.float64)
        self.obs_var = None if obs_var is None else np.asarray(obs_var, dtype=np.float64)
        self.epsilon = float(epsilon)
        self.clip_obs = float(clip_obs)
        self.base = base
        self.residual_scale = float(residual_scale)
        self.metadata = dict(metadata or {})
        self.path = None if path is None else Path(path)

    # -------------------------------------------------------------------------------------
    @classmethod
    def load(cls, path: str | os.PathLike, cfg: ScenarioConfig | None = None,
             device: str = "cpu") -> SB3Policy:
        """Load ``path`` (an SB3 .zip) with its sidecars (module docstring).

        Args:
            path: the model zip.
            cfg: the scenario it will act in; needed for residual mode (the classical
                controller's scenario), else taken from the sidecar's ``"scenario"``.
            device: torch device of the model.
        """
        zip_path = Path(path)
        if not zip_path.is_file() and zip_path.with_name(zip_path.name + ".zip").is_file():
            zip_path = zip_path.with_name(zip_path.name + ".zip")  # SB3 appends .zip on save
        if not zip_path.is_file():
            raise FileNotFoundError(f"policy file {str(path)!r} does not exist (expected an SB3 "
                                    "model .zip saved with model.save)")
        meta_path, stats_path = sidecar_paths(zip_path)
        meta = _read_json(meta_path) if meta_path.is_file() else {}
        refuse_action_maps(meta, meta_path)
        model = cls._load_model(zip_path, meta.get("algo"), device)
        norm: dict[str, Any] = {}
        if stats_path is not None:
            norm = cls._read_vecnormalize(stats_path)
        residual = meta.get("residual")
        base = None
        scale = 1.0
        if residual not in (None, False, "", "none"):
            if residual != "classical":
                raise ValueError(f"{meta_path}: residual = {residual!r} is not supported: "
                                 "allowed 'classical' or null")
            if "residual_scale" not in meta:
                raise ValueError(f"{meta_path}: a residual model needs \"residual_scale\" (the "
                                 "weight of its action in clip(base + scale * model, -1, 1))")
            scale = float(meta["residual_scale"])
            if cfg is None:
                cfg = cls._scenario_from_metadata(meta, meta_path)
            from tether_gym.agents.classical import ClassicalController  # lazy: optional module

            base = ClassicalController(cfg)
        if cfg is None and meta.get("scenario") is not None:
            # a goal-conditioned scenario's observation and action sizes need its config
            # (its pump's action component), which the sidecar names
            try:
                sc = cls._scenario_from_metadata(meta, meta_path)
            except (ValueError, OSError):
                sc = None
            if sc is not None and sc.goal.goal_enabled:
                cfg = sc
        return cls(model, base=base, residual_scale=scale, cfg=cfg, metadata=meta,
                   path=zip_path, **norm)

    @staticmethod
    def _load_model(zip_path: Path, algo: str | None, device: str):
        guarded = _is_guarded(zip_path)

        def load(name):
            cls = _algorithm(name)
            # a guarded zip (refuse_plain_loading) records MappedAgentPolicy: build the
            # algorithm's own MLP policy, whose weights the zip holds
            custom = {"policy_class": cls.policy_aliases["MlpPolicy"]} if guarded else None
            return cls.load(zip_path, device=device, custom_objects=custom)

        if algo:
            return load(algo)
        errors = []
        for name in ALGORITHMS:
            try:
                model = load(name)
            except Exception as exc:  # any failure means: not this algorithm
                errors.append(f"{name}: {type(exc).__name__}: {exc}")
                continue
            if _policy_matches(name, model):
                return model
            errors.append(f"{name}: loaded a {type(model.policy).__name__}")
        raise ValueError(f"could not load {zip_path} as {', '.join(ALGORITHMS)} (add a sidecar "
                         f"{zip_path.with_suffix('.json').name} with \"algo\"): "
                         + "; ".join(errors))

    @staticmethod
    def _read_vecnormalize(stats_path: Path) -> dict[str, Any]:
        """The observation statistics of a pickled VecNormalize (no env needed)."""
        with open(stats_path, "rb") as f:
            vn = pickle.load(f)  # the user's own training output (pickle runs code)
        if not getattr(vn, "norm_obs", True):
            return {}
        rms = vn.obs_rms
        if isinstance(rms, dict):
            raise ValueError(f"{stats_path}: dict observation statistics are not supported "
                             "(the formation env's observation is a Box)")
        return {"obs_mean": rms.mean, "obs_var": rms.var, "epsilon": vn.epsilon,
                "clip_obs": vn.clip_obs}

    @staticmethod
    def _scenario_from_metadata(meta: dict[str, Any], meta_path: Path) -> ScenarioConfig:
        if "scenario" not in meta:
            raise ValueError(f"{meta_path}: a residual model needs its scenario: pass cfg= or "
                             "add \"scenario\" to the sidecar")
        _, scenario = resolve_scenario(meta["scenario"])
        config = meta.get("config")
        overrides = meta.get("overrides") or {}
        return load_scenario(scenario, config if isinstance(config, dict) else None, **overrides)

    # -------------------------------------------------------------------------------------
    @property
    def is_residual(self) -> bool:
        return self.base is not None

    def normalize(self, obs: np.ndarray) -> np.ndarray:
        """The observation the model sees: VecNormalize.normalize_obs's (float32), or obs itself."""
        x = np.asarray(obs)
        if self.obs_mean is None:
            return x
        z = np.clip((x - self.obs_mean) / np.sqrt(self.obs_var + self.epsilon), -self.clip_obs,
                    self.clip_obs)
        return z.astype(np.float32)

    def _legacy(self, obs: np.ndarray) -> np.ndarray:
        """The observation as the v0 agents saw it: without the unstable-mode coordinate, and
        the length errors linear, e / L_i."""
        if self.cfg is None:
            raise ValueError(f"the model {self.path} was trained on the v0 observation; load it "
                             "with its scenario (SB3Policy.load(path, cfg)) or a sidecar naming "
                             "it, so that its length errors can be re-scaled")
        if getattr(self, "_decoder", None) is None:
            from tether_gym.agents.base import observation_decoder

            self._decoder = observation_decoder(self.cfg)
        x = np.array(obs, dtype=np.float64)
        decoded = self._decoder.decode(x)
        scale = self._decoder.length_scale_m
        for i in range(self.n_tethers):
            base = TETHER_BASE + OBS_PER_TETHER * i
            x[..., base + T_ERR_TARGET] = decoded.length_error_target_m[..., i] / scale[i]
            x[..., base + T_ERR_SCHED] = decoded.length_error_schedule_m[..., i] / scale[i]
        return np.delete(x, OBS_HALO_MODE, axis=-1).astype(np.float32)

    def act(self, obs: np.ndarray, deterministic: bool = True) -> np.ndarray:
        return self.predict(obs, deterministic=deterministic)[0]

    def predict(self, obs: np.ndarray, state: Any = None, episode_start: np.ndarray | None = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        """SB3's ``predict`` on the normalised observation (plus the base action if residual).

        obs (D,) -> actions (A,), or (B, D) -> (B, A), float32 in [-1, 1].  ``state`` is the
        base controller's (residual mode) or the model's recurrent state.
        """
        x = np.asarray(obs)
        size = self.obs_size + self.legacy_layout  # the env's observation
        if x.shape[-1:] != (size,) or x.ndim not in (1, 2):
            raise ValueError(f"observation has shape {x.shape}, expected ({size},) or "
                             f"(B, {size})")
        x_model = self._legacy(x) if self.legacy_layout else x
        z = self.normalize(x_model)
        if self.base is None:
            actions, state = self.model.predict(z, state=state, episode_start=episode_start,
                                                deterministic=deterministic)
            return np.clip(actions, -1.0, 1.0).astype(np.float32), state
        from tether_gym.agents.residual import residual_action  # lazy: optional module

        base_actions, state = self.base.predict(x, state=state, episode_start=episode_start,
                                                deterministic=deterministic)
        model_actions, _ = self.model.predict(z, deterministic=deterministic)
        out = residual_action(np.asarray(base_actions), np.asarray(model_actions),
                              self.residual_scale)
        return np.clip(out, -1.0, 1.0).astype(np.float32), state

    def __repr__(self) -> str:
        kind = "residual on classical" if self.is_residual else "direct"
        return f"SB3Policy({type(self.model).__name__}, {kind}, path={str(self.path)!r})"
