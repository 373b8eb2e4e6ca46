"""TorchRL's PettingZooWrapper (TorchRL 0.14, what BenchMARL builds on) wraps the parallel env.

The wrapper infers its info spec from the infos of the first reset (a float32 `Unbounded` per key, of the
value's shape) and writes every later info into it, so the env's fixed info schema (`spaces.INFO_FIELDS`) is
what lets it construct and run across episode ends. mpe2's simple_tag is the control.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

pytest.importorskip("torchrl")  # an optional dependency: installed by the dev extra

import torch  # noqa: E402
from tensordict import TensorDictBase  # noqa: E402
from torchrl.envs.libs.pettingzoo import PettingZooWrapper  # noqa: E402
from torchrl.envs.utils import check_env_specs  # noqa: E402

from pursuit_env.envs import parallel_env  # noqa: E402
from pursuit_env.envs import spaces as sp  # noqa: E402
from pursuit_env.game import partition  # noqa: E402

P, E = sp.PURSUER, sp.EVADER
GROUPS = {"pursuer": [P], "evader": [E]}
"""One group per agent: the two agents' observation and action specs differ, so they cannot share one."""

# TorchRL 0.14 warns that it is tested against PettingZoo 1.24.3 only.
pytestmark = pytest.mark.filterwarnings("ignore:PettingZoo in TorchRL is tested:UserWarning")

START = (0.0, 1.035)
"""Straight ahead of the pursuer, 0.035 m outside capture: driving at it at Vp = 1 captures within step 4."""
MAX_TIME = 0.06
"""Standing still from START, the episode truncates after 6 steps."""


def wrap(pursuer_obs: str, **kwargs: Any) -> PettingZooWrapper:
    """The construction that works: a parallel env, one group per agent, no mask (both agents act every step
    and end together, and the env returns both agents' data on the last step), Box actions as they are."""
    return PettingZooWrapper(
        env=parallel_env(pursuer_obs=pursuer_obs, start=START, max_time=MAX_TIME, **kwargs),
        group_map=GROUPS,
        use_mask=False,
        categorical_actions=False,
        return_state=True,
        seed=0,
    )


def capture_then_truncate_policy() -> Callable[[TensorDictBase], TensorDictBase]:
    """Odd episodes: the pursuer drives straight at the evader (capture at step 4); even ones: it stands
    still (truncation after 6 steps). The evader stands still. Episodes are counted on the info's time = 0."""
    episodes = [0]

    def policy(td: TensorDictBase) -> TensorDictBase:
        if td["evader", "info", "time"].item() == 0.0:
            episodes[0] += 1
        speed = 1.0 if episodes[0] % 2 else 0.0
        td["pursuer", "action"] = torch.full((1, 2), speed)
        td["evader", "action"] = torch.zeros(1, 2)
        return td

    return policy


def reference_infos(pursuer_obs: str, steps: int) -> list[dict[str, Any]]:
    """The evader's infos after each step of the same policy run on the bare parallel env (reset on the end)."""
    penv = parallel_env(pursuer_obs=pursuer_obs, start=START, max_time=MAX_TIME)
    penv.reset(seed=0)
    out, episode = [], 1
    for _ in range(steps):
        speed = 1.0 if episode % 2 else 0.0
        *_, infos = penv.step({P: np.full(2, speed), E: np.zeros(2)})
        out.append(infos[E])
        if not penv.agents:
            penv.reset()
            episode += 1
    return out


def test_info_spec_is_the_info_schema() -> None:
    env = wrap("state")
    for group in GROUPS:
        spec = env.observation_spec[group, "info"]
        assert set(spec.keys()) == set(sp.INFO_FIELDS)
        for key, field in sp.INFO_FIELDS.items():
            assert spec[key].shape == (1, *field.shape), key
            assert spec[key].dtype == torch.float32, key  # the wrapper stores every info entry as float32
    assert env.group_map == GROUPS


@pytest.mark.parametrize(
    "pursuer_obs, obs_shape, obs_dtype",
    [("state", (2,), torch.float32), ("bearings", (27,), torch.float32), ("image", (480, 640, 3), torch.uint8)],
)
def test_check_env_specs(pursuer_obs: str, obs_shape: tuple[int, ...], obs_dtype: torch.dtype) -> None:
    env = wrap(pursuer_obs)
    assert env.observation_spec["pursuer", "observation"].shape == (1, *obs_shape)
    assert env.observation_spec["pursuer", "observation"].dtype == obs_dtype
    check_env_specs(env, seed=0)
    check_env_specs(env, break_when_any_done="both")


@pytest.mark.parametrize("pursuer_obs", ["state", "bearings", "image"])
def test_rollout_across_a_capture_and_a_truncation(pursuer_obs: str) -> None:
    """12 steps: captured at step 4, reset, truncated at step 10 (6 steps later), reset; the info entries keep
    their shape and dtype throughout and equal the bare env's infos (as float32)."""
    env = wrap(pursuer_obs)
    steps = 12
    td = env.rollout(steps, policy=capture_then_truncate_policy(), break_when_any_done=False)
    assert td.batch_size == (steps,)
    nxt = td["next"]
    capture, truncation = 3, 9  # step indices
    expected_done = torch.zeros(steps, dtype=torch.bool)
    expected_done[[capture, truncation]] = True
    expected_term = torch.zeros(steps, dtype=torch.bool)
    expected_term[capture] = True
    for where in ((), ("pursuer",), ("evader",)):
        assert torch.equal(nxt[(*where, "done")].flatten(), expected_done), where
        assert torch.equal(nxt[(*where, "terminated")].flatten(), expected_term), where
        assert torch.equal(nxt[(*where, "truncated")].flatten(), expected_done & ~expected_term), where
    ref = reference_infos(pursuer_obs, steps)
    for group in GROUPS:
        for data in (td[group, "info"], nxt[group, "info"]):
            assert set(data.keys()) == set(sp.INFO_FIELDS)
            for key, field in sp.INFO_FIELDS.items():
                assert data[key].shape == (steps, 1, *field.shape) and data[key].dtype == torch.float32, key
        info = nxt[group, "info"]
        for key in sp.INFO_FIELDS:
            want = torch.as_tensor(np.array([r[key] for r in ref], dtype=np.float32))
            torch.testing.assert_close(info[key][:, 0], want, rtol=0, atol=0, msg=f"{group} info[{key!r}]")
    info = nxt["evader", "info"]
    assert info["captured"].flatten().tolist() == [float(i == capture) for i in range(steps)]
    assert info["region"][capture].item() == partition.REGION_CAPTURED
    assert info["capture_time"][capture].item() == pytest.approx(0.035, abs=1e-6)
    assert info["capture_time"][truncation].item() == math.inf
    assert info["time"][truncation].item() == pytest.approx(MAX_TIME, abs=1e-6)
    # after each end the rollout reset the env: the next step starts from time 0
    assert td["evader", "info", "time"][[0, capture + 1, truncation + 1]].flatten().tolist() == [0.0, 0.0, 0.0]
    if pursuer_obs == "image":
        assert td["next", "pursuer", "observation"].dtype == torch.uint8 and td["next", "pursuer", "observation"].any()


def test_random_rollout_over_several_episodes() -> None:
    """Random actions from random starts, 0.3 s (30-step) episodes over 150 steps: at least 5 ends, each a
    capture (terminated, `captured` 1, a finite `capture_time`, region 0) or a truncation after 30 steps."""
    torch.manual_seed(0)
    env = PettingZooWrapper(
        env=parallel_env(pursuer_obs="state", max_time=0.3), group_map=GROUPS, categorical_actions=False, seed=3
    )
    td = env.rollout(150, break_when_any_done=False)
    done, term, trunc = (td["next", key].flatten() for key in ("done", "terminated", "truncated"))
    assert done.sum().item() >= 5 and torch.equal(done, term | trunc) and not torch.any(term & trunc)
    for group in GROUPS:
        info = td["next", group, "info"]
        captured = info["captured"].flatten()
        assert set(captured.tolist()) <= {0.0, 1.0} and torch.equal(captured == 1, term)
        assert torch.equal(torch.isfinite(info["capture_time"].flatten()), term)
        assert torch.equal(info["region"].flatten() == partition.REGION_CAPTURED, term)
        assert set(info["region"].flatten().tolist()) <= {0.0, 1.0, 2.0}
    ends = done.nonzero().flatten()
    lengths = torch.diff(ends, prepend=torch.tensor([-1]))
    assert torch.all(lengths[trunc[ends]] == 30) and torch.all(lengths[term[ends]] <= 30)


def test_use_mask_marks_both_agents_at_the_end() -> None:
    """With use_mask=True (not needed here) the mask is False exactly on the steps where the episode ended."""
    env = PettingZooWrapper(
        env=parallel_env(pursuer_obs="state", start=START, max_time=MAX_TIME),
        group_map=GROUPS,
        use_mask=True,
        categorical_actions=False,
        seed=0,
    )
    check_env_specs(env)
    td = env.rollout(12, policy=capture_then_truncate_policy(), break_when_any_done=False)
    for group in GROUPS:
        assert torch.equal(td["next", group, "mask"].flatten(), ~td["next", "done"].flatten())


def test_the_old_infos_break_the_wrapper(monkeypatch: pytest.MonkeyPatch) -> None:
    """The two failures this schema fixes (the issue's): a region name fails at construction; with numbers
    only, keys that appear at the episode's end (`captured`, `capture_time`) fail at the first end."""
    from pursuit_env.envs.world import PursuitWorld

    fixed = PursuitWorld.info

    def named(self: PursuitWorld) -> dict[str, Any]:
        return {**fixed(self), "region": sp.REGION_NAMES[self.region]}

    monkeypatch.setattr(PursuitWorld, "info", named)
    with pytest.raises(TypeError, match="str"):
        wrap("state")

    def growing(self: PursuitWorld) -> dict[str, Any]:
        out = fixed(self)
        if not self.done:
            del out["captured"], out["capture_time"]
        return out

    monkeypatch.setattr(PursuitWorld, "info", growing)
    env = wrap("state")
    env.rollout(3, policy=capture_then_truncate_policy())  # no end yet: fine
    with pytest.raises((KeyError, TypeError)):  # 0.14.1: TypeError, the missing entry being None
        env.rollout(12, policy=capture_then_truncate_policy(), break_when_any_done=False)


def test_mpe2_simple_tag_control() -> None:
    """The control: mpe2's simple_tag (continuous actions) passes the same checks across episode ends."""
    simple_tag = pytest.importorskip("mpe2.simple_tag_v4")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        tag = simple_tag.parallel_env(continuous_actions=True, max_cycles=5)
    env = PettingZooWrapper(env=tag, categorical_actions=False, seed=0)
    assert env.group_map == {"adversary": ["adversary_0", "adversary_1", "adversary_2"], "agent": ["agent_0"]}
    check_env_specs(env, break_when_any_done="both")
    td = env.rollout(12, break_when_any_done=False)
    assert td["next", "done"].flatten().nonzero().flatten().tolist() == [4, 9]
    assert torch.all(td["next", "agent", "truncated"].flatten()[[4, 9]])
