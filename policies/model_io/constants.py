"""The format's names and versions, the allow-lists of the safe loader and the bounds on what a file may ask for."""

from __future__ import annotations

METADATA_FORMAT = "pursuit-env-learned-policy"
METADATA_VERSION = 2
"""2: the metadata describes the safe export in ``"policy"``; 1 (before): only SB3's zip."""
METADATA_VERSIONS = (1, 2)
OBS_LAYOUT_VERSION = 1
"""Bumped whenever an observation layout below changes; models saved under another version are refused."""
POLICY_FORMAT = "sb3-policy-state-dict-npz"
POLICY_FORMAT_VERSION = 1

PURSUER_STATE_FIELDS = ("x", "y")
"""Layout of `PursuerEnv(pursuer_obs="state")`'s observation: the reduced state (Eq. 1), float32."""

ROLES = ("evader", "pursuer")
ALGOS = ("ppo", "sac", "td3", "a2c", "ddpg")

POLICY_CLASSES = {
    "ppo": "ActorCriticPolicy",
    "a2c": "ActorCriticPolicy",
    "sac": "SACPolicy",
    "td3": "TD3Policy",
    "ddpg": "TD3Policy",
}
"""The SB3 policy class each algorithm's ``MlpPolicy`` is (the only classes the safe loader builds)."""

ACTIVATIONS = ("Tanh", "ReLU", "LeakyReLU", "ELU", "GELU", "SiLU", "Sigmoid", "Identity")
"""Activation names the safe loader accepts; each maps to the torch.nn class of that name (nothing else)."""

MAX_METADATA_BYTES = 16 * 2**20
MAX_WEIGHTS_BYTES = 256 * 2**20
MAX_LAYERS = 8
MAX_LAYER_WIDTH = 1024
MAX_CRITICS = 4
MAX_OBS_DIM = 4096
MAX_ABS_FLOAT = 1e6
"""Bounds on what a metadata file may ask the loader to build (a hostile file could ask for a huge network)."""

_NET_ARCH_KEYS = {"ActorCriticPolicy": ("pi", "vf"), "SACPolicy": ("pi", "qf"), "TD3Policy": ("pi", "qf")}
_KWARGS: dict[str, dict[str, str]] = {
    "ActorCriticPolicy": {
        "net_arch": "net_arch",
        "activation_fn": "activation",
        "ortho_init": "bool",
        "use_sde": "bool",
        "log_std_init": "float",
        "full_std": "bool",
        "use_expln": "bool",
        "squash_output": "bool",
        "share_features_extractor": "bool",
        "normalize_images": "bool",
    },
    "SACPolicy": {
        "net_arch": "net_arch",
        "activation_fn": "activation",
        "use_sde": "bool",
        "log_std_init": "float",
        "use_expln": "bool",
        "clip_mean": "float",
        "n_critics": "critics",
        "share_features_extractor": "bool",
        "normalize_images": "bool",
    },
    "TD3Policy": {
        "net_arch": "net_arch",
        "activation_fn": "activation",
        "n_critics": "critics",
        "share_features_extractor": "bool",
        "normalize_images": "bool",
    },
}
"""Per policy class: the constructor keywords the export stores (all of them required) and their kind."""
_SPACE_DTYPES = ("float32", "float64")
_WEIGHT_DTYPES = ("float16", "float32", "float64")
