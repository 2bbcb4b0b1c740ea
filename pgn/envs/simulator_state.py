"""A Gymnasium sub-environment's state as plain values (numbers, strings, bytes, lists and
dicts of them; an array is its bytes, dtype and shape, which a checkpoint copies cheaply), so
that a checkpoint read with torch.load(weights_only=True) can hold episodes that continue across
batches, and a resumed run steps on exactly as an uninterrupted one.

A sub-environment (gymnasium.make's wrapper chain: TimeLimit, OrderEnforcing, PassiveEnvChecker,
then the environment) is its state once these are written down:
- every plain attribute (None, bool, int, float, str, numpy arrays and scalars, tuples and lists
  of them) of each layer: TimeLimit's elapsed steps, a classic-control environment's `state`,
  CartPole's steps_beyond_terminated, ...;
- the environment's numpy Generator (its bit generator's state), which draws the resets;
- for MuJoCo, the simulator: mj_getState(mjSTATE_INTEGRATION) (time, qpos, qvel, act, warm
  start, controls, applied forces, mocap: everything mj_step reads), and every array of MjData
  sized by the model (positions, frames, centres of mass that mj_step left and that some
  environments read before they step, e.g. Ant's torso position).
`unsupported(env)` names the families this cannot describe: a Box2D world, an emulator, or
an environment of unknown make, whose hidden objects would be lost without an error.
"""

from __future__ import annotations

import numpy as np

FAMILIES = ("gymnasium.envs.classic_control", "gymnasium.envs.mujoco")
_NUMERIC = "biuf"  # numpy dtype kinds whose arrays are their bytes


def unsupported(env) -> str | None:
    """Why `env` (one sub-environment) cannot be saved as plain values, or None."""
    module = type(env.unwrapped).__module__
    if any(module == family or module.startswith(family + ".") for family in FAMILIES):
        return None
    return (
        f"its environment class {type(env.unwrapped).__name__} (module {module}) is outside the "
        f"families whose state pgn can write into a checkpoint ({', '.join(FAMILIES)})"
    )


def save(env) -> dict:
    """env's state: {"layers": [{name: value}] outermost first, "rng": bit generator state,
    "mujoco": {...} for a MuJoCo environment}."""
    layers = [_plain_attributes(layer) for layer in _layers(env)]
    state = {"layers": layers, "rng": env.unwrapped.np_random.bit_generator.state}
    if hasattr(env.unwrapped, "data") and type(env.unwrapped).__module__.startswith(FAMILIES[1]):
        state["mujoco"] = _save_mujoco(env.unwrapped.model, env.unwrapped.data)
    return state


def restore(env, state: dict) -> None:
    """Put back into `env`, made by the same gymnasium.make, a state that `save` gave."""
    layers = _layers(env)
    if len(layers) != len(state["layers"]):
        raise ValueError(
            f"restore: the environment has {len(layers)} wrapper layers, the saved state "
            f"{len(state['layers'])}: it was made differently"
        )
    for layer, attributes in zip(layers, state["layers"], strict=True):
        for name, value in attributes.items():
            setattr(layer, name, _decode(value))
    env.unwrapped.np_random.bit_generator.state = state["rng"]
    if "mujoco" in state:
        _restore_mujoco(env.unwrapped.model, env.unwrapped.data, state["mujoco"])


def _layers(env) -> list:
    layers = [env]
    while hasattr(layers[-1], "env"):
        layers.append(layers[-1].env)
    return layers


def _plain_attributes(layer) -> dict:
    encoded = {name: _encode(value) for name, value in vars(layer).items()}
    return {name: value for name, value in encoded.items() if value is not _SKIP}


_SKIP = object()  # a value that is not plain (a space, a renderer, the MuJoCo model): not saved


def _encode(value):
    """A plain value as numbers, strings, bytes, lists and dicts, or _SKIP."""
    if isinstance(value, np.ndarray):
        if value.dtype.kind not in _NUMERIC:
            return _SKIP
        return {"array": value.tobytes(), "dtype": value.dtype.str, "shape": list(value.shape)}
    if isinstance(value, np.generic):  # before float: np.float64 is a float
        return (
            {"scalar": value.item(), "dtype": value.dtype.str}
            if value.dtype.kind in _NUMERIC
            else _SKIP
        )
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    if isinstance(value, (tuple, list)):
        items = [_encode(item) for item in value]
        if any(item is _SKIP for item in items):
            return _SKIP
        return {"tuple" if isinstance(value, tuple) else "list": items}
    return _SKIP


def _decode(value):
    if not isinstance(value, dict):
        return value
    if "array" in value:
        flat = np.frombuffer(value["array"], dtype=np.dtype(value["dtype"]))
        return flat.reshape(value["shape"]).copy()
    if "scalar" in value:
        return np.dtype(value["dtype"]).type(value["scalar"])
    items = [_decode(item) for item in value.get("tuple", value.get("list"))]
    return tuple(items) if "tuple" in value else items


def _save_mujoco(model, data) -> dict:
    import mujoco

    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    integration = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, integration, spec)
    fresh = mujoco.MjData(model)  # its arrays' shapes are the model's; the others vary per step
    arrays = {}
    for name in dir(data):
        value = getattr(data, name, None)
        if name.startswith("_") or not isinstance(value, np.ndarray) or value.size == 0:
            continue
        if value.shape == getattr(fresh, name).shape and value.dtype.kind in _NUMERIC:
            arrays[name] = _encode(value)
    return {"integration": _encode(integration), "arrays": arrays}


def _restore_mujoco(model, data, state: dict) -> None:
    import mujoco

    for name, value in state["arrays"].items():
        getattr(data, name)[...] = _decode(value)
    integration = _decode(state["integration"])
    mujoco.mj_setState(model, data, integration, mujoco.mjtState.mjSTATE_INTEGRATION)
