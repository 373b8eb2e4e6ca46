"""Trained models on disk: the metadata JSON, the safe export (weights as arrays) and SB3's own zip.

A trained model ``PATH`` is up to three files side by side (``PATH`` may also be a training output folder,
whose files are ``model.*``):

``PATH.json``
    The metadata: the role, the algorithm, the GameParams, dt and max_time it was trained for, the
    observation layout, the opponent, the training steps, the seed, the evaluation results and, in
    ``"policy"``, everything needed to rebuild the network (see `policy_spec`).
``PATH.npz``
    The safe export: the arrays of the SB3 policy's ``state_dict``, written by `numpy.savez` and read back
    with ``numpy.load(..., allow_pickle=False)``. Loading it runs no code from the file: the network is
    rebuilt from an allow-list of SB3 policy classes and activations named in the JSON, then the arrays
    are copied in with a strict ``load_state_dict``.
``PATH.zip``
    SB3's own ``save``: kept for resuming training. Its ``data`` entry holds cloudpickled objects, so
    ``load`` **runs code from the file**; it is read only with ``trust=True`` (``--trust-model``).

`load_policy` / `load_model` is the loader of `policies.learned`; `export_safe` turns a (trusted) zip into
the safe export (``python -m policies.model_io export PATH``). See docs/models.md.

Submodules (one job each):

- ``policies.model_io.constants``: the format names and versions, the allow-lists (``ROLES``, ``ALGOS``,
  ``POLICY_CLASSES``, ``ACTIVATIONS``) and the bounds (``MAX_*``) on what a metadata file may ask for.
- ``policies.model_io.checks``: the small value checks the validators share.
- ``policies.model_io.files``: ``ModelFiles``, ``model_files``, ``model_paths`` (the files of ``PATH``).
- ``policies.model_io.metadata``: the metadata JSON (``save_metadata``, ``load_metadata``,
  ``validate_metadata``), ``observation_layout``, the GameParams as JSON, and the checks of a model against its
  metadata (``check_observation_layout``, ``check_params``, ``expected_spaces``, ``check_spaces``).
- ``policies.model_io.spec``: the ``"policy"`` section (``policy_spec``, ``validate_policy_spec``,
  ``box_to_dict``, ``box_from_dict``) and the allow-listed SB3 classes and activations.
- ``policies.model_io.weights``: the ``.npz`` weights (``save_weights``, ``read_weights``) and ``file_sha256``.
- ``policies.model_io.loading``: ``build_policy``, ``load_policy``, ``load_sb3_model``, ``load_model`` and
  ``UntrustedModelError`` / ``untrusted_zip_message`` (the trust handling).
- ``policies.model_io.export``: ``export_policy``, ``export_safe`` and the command line (``main``, run by
  ``python -m policies.model_io``).
"""

from policies.model_io.constants import (
    ACTIVATIONS,
    ALGOS,
    METADATA_FORMAT,
    METADATA_VERSION,
    OBS_LAYOUT_VERSION,
    POLICY_CLASSES,
    POLICY_FORMAT,
    PURSUER_STATE_FIELDS,
    ROLES,
)
from policies.model_io.export import export_policy, export_safe, main
from policies.model_io.files import ModelFiles, model_files, model_paths
from policies.model_io.loading import (
    UntrustedModelError,
    build_policy,
    load_model,
    load_policy,
    load_sb3_model,
    untrusted_zip_message,
)
from policies.model_io.metadata import (
    check_observation_layout,
    check_params,
    check_spaces,
    controls_body,
    expected_spaces,
    load_metadata,
    model_pursuer_obs,
    observation_layout,
    params_from_dict,
    params_to_dict,
    save_metadata,
    validate_metadata,
)
from policies.model_io.spec import box_from_dict, box_to_dict, policy_spec, validate_policy_spec
from policies.model_io.weights import file_sha256, read_weights, save_weights

__all__ = [
    "ACTIVATIONS",
    "ALGOS",
    "METADATA_FORMAT",
    "METADATA_VERSION",
    "OBS_LAYOUT_VERSION",
    "POLICY_CLASSES",
    "POLICY_FORMAT",
    "PURSUER_STATE_FIELDS",
    "ROLES",
    "ModelFiles",
    "UntrustedModelError",
    "box_from_dict",
    "box_to_dict",
    "build_policy",
    "check_observation_layout",
    "check_params",
    "check_spaces",
    "controls_body",
    "expected_spaces",
    "export_policy",
    "export_safe",
    "file_sha256",
    "load_metadata",
    "load_model",
    "load_policy",
    "load_sb3_model",
    "main",
    "model_files",
    "model_paths",
    "model_pursuer_obs",
    "observation_layout",
    "params_from_dict",
    "params_to_dict",
    "policy_spec",
    "read_weights",
    "save_metadata",
    "save_weights",
    "untrusted_zip_message",
    "validate_metadata",
    "validate_policy_spec",
]
