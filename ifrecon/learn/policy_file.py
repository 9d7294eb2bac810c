"""Save a trained :class:`~ifrecon.learn.bc.Policy` to one file and load it back.

The file is a ``torch.save`` dictionary of tensors, numbers, strings and lists only, so it
loads with ``torch.load(weights_only=True)`` (no pickled code runs): the network's weights
and layer sizes, the standardisation, the action range, the look-ahead, the phase clock and
what the policy was trained on. Written to a temporary file and renamed into place.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ifrecon.exceptions import BadPolicyFile
from ifrecon.io.atomic import atomic_write
from ifrecon.learn.bc import Policy, _torch, mlp

FORMAT, VERSION = "ifrecon-policy", 1
_ARRAYS = ("mean_s", "std_s", "mean_a", "std_a", "low", "high")


def save_policy(policy: Policy, path: str | Path, *, overwrite: bool = False) -> Path:
    """Write ``policy`` to ``path`` (atomically); returns the path.

    An existing ``path`` is replaced only with ``overwrite=True`` and only when it is a
    policy file ifrecon wrote.
    """
    from ifrecon.io.ownership import claim_output
    from ifrecon.version import GENERATOR

    claim_output(path, overwrite=overwrite, flag="overwrite=True", kind=".pt")
    torch = _torch()
    linear = [m for m in policy.model if isinstance(m, torch.nn.Linear)]
    payload: dict[str, Any] = {
        "format": FORMAT, "version": VERSION, "generator": GENERATOR,
        "layers": [linear[0].in_features] + [m.out_features for m in linear],
        "state_dict": policy.model.state_dict(),
        "losses": list(policy.losses), "episode_length": float(policy.episode_length),
        "horizon": int(policy.horizon),
        "inputs": None if policy.inputs is None else list(policy.inputs),
        "meta": {k: v for k, v in policy.meta.items()
                 if isinstance(v, str | int | float | bool)},
    }
    for name in _ARRAYS:
        value = getattr(policy, name)
        payload[name] = None if value is None else torch.as_tensor(np.asarray(value))
    path = Path(path)
    with atomic_write(path, "wb") as handle:
        torch.save(payload, handle)
    return path


def load_policy(path: str | Path) -> Policy:
    """Read a policy :func:`save_policy` wrote.

    Raises:
        BadPolicyFile: The file is missing, unreadable or not such a policy.
    """
    torch = _torch()
    path = Path(path)
    if not path.is_file():
        raise BadPolicyFile(path, "no such file")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:  # torch raises several kinds for a file that is not its own
        raise BadPolicyFile(path, f"not a torch file ({type(err).__name__})") from err
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise BadPolicyFile(path, "a torch file, but not an ifrecon policy")
    if payload.get("version") != VERSION:
        raise BadPolicyFile(path, f"policy format version {payload.get('version')!r}, this "
                            f"ifrecon reads version {VERSION}")
    layers = [int(v) for v in payload["layers"]]
    model = mlp(layers[0], layers[-1], tuple(layers[1:-1]))
    try:
        model.load_state_dict(payload["state_dict"])
    except RuntimeError as err:
        raise BadPolicyFile(path, f"weights that do not fit layers {layers}") from err
    model.eval()
    arrays = {name: None if payload[name] is None else payload[name].numpy().astype(float)
              for name in _ARRAYS}
    standardisation = [arrays[name] for name in ("mean_s", "std_s", "mean_a", "std_a")]
    if any(a is None for a in standardisation):
        raise BadPolicyFile(path, "a policy without its standardisation")
    mean_s, std_s, mean_a, std_a = (np.asarray(a, dtype=float) for a in standardisation)
    return Policy(model, mean_s, std_s, mean_a, std_a,
                  [float(v) for v in payload["losses"]], float(payload["episode_length"]),
                  arrays["low"], arrays["high"], int(payload["horizon"]),
                  dict(payload["meta"]),
                  None if payload["inputs"] is None else tuple(payload["inputs"]))
