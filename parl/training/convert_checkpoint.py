"""Convert checkpoints written before parl stored data only, once:

    python -m parl.training.convert_checkpoint RUN_DIR_OR_FILE [...] [--yes]

A file that already loads with torch.load(weights_only=True) is left alone. Any other .pt file is
UNPICKLED (torch.load(weights_only=False)): that runs whatever code the file names, so convert
only files you trust (your own runs). Its contents are turned into data (numpy arrays and
numpy's RNG state tuple into tensors, OmegaConf objects into plain dicts and lists), checked to
be loadable with weights_only=True, and written back atomically; the original stays beside it
as <file>.pickled. A run dir converts its checkpoint.pt, checkpoint.prev.pt, best.pt and
candidates/eval_*.pt. Exit code 0 when everything is data now, 1 when a file could not be
converted, 2 on bad arguments or when --yes was not given and the answer was not yes.
"""
from __future__ import annotations

import argparse
import os
import shutil
import sys
from pathlib import Path

import numpy as np
import torch
from omegaconf import OmegaConf

from parl.training.checkpoint import CheckpointError, UnsafeCheckpoint, check_plain, load, save_atomic

WARNING = ("WARNING: converting unpickles each old checkpoint (torch.load weights_only=False), which runs any "
           "code the file names. Convert only files you trust.")


def files_of(target: Path) -> list[Path]:
    if target.is_dir():
        return [p for p in (target / "checkpoint.pt", target / "checkpoint.prev.pt", target / "best.pt")
                if p.is_file()] + sorted((target / "candidates").glob("eval_*.pt"))
    return [target]


def to_data(obj):
    """obj with every numpy array, numpy scalar, numpy RNG state tuple and OmegaConf node made data."""
    if OmegaConf.is_config(obj):
        return OmegaConf.to_container(obj, resolve=True)
    if isinstance(obj, tuple) and len(obj) == 5 and obj[0] == "MT19937" and isinstance(obj[1], np.ndarray):
        name, key, pos, has_gauss, cached = obj   # np.random.get_state(): parl.training.run_state's dict
        return {"bit_generator": str(name), "key": torch.from_numpy(np.asarray(key, dtype=np.int64)),
                "pos": int(pos), "has_gauss": int(has_gauss), "cached_gaussian": float(cached)}
    if isinstance(obj, np.ndarray):
        return torch.from_numpy(np.array(obj))
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, torch.device):
        return None if obj.type == "cpu" else str(obj)   # as today's saves write a storage's device
    if isinstance(obj, dict):
        if type(obj) is dict:
            return {to_data(k): to_data(v) for k, v in obj.items()}
        out = type(obj)((to_data(k), to_data(v)) for k, v in obj.items())
        if hasattr(obj, "_metadata"):
            # A state_dict's OrderedDict carries its structure here (a TensorDict's batch size per
            # sub-dict, which a replay buffer's storage needs to load); torch.save keeps it.
            out._metadata = to_data(obj._metadata)
        return out
    if type(obj) in (list, tuple):
        return type(obj)(to_data(v) for v in obj)
    return obj


def convert(path: Path) -> str:
    """'data already' or 'converted'; CheckpointError/TypeError when the file cannot be made data."""
    try:
        load(path)
        return "data already"
    except UnsafeCheckpoint:
        pass
    obj = torch.load(path, map_location="cpu", weights_only=False)   # the one trusted unpickling
    data = to_data(obj)
    check_plain(data, path.name)
    backup = path.with_name(path.name + ".pickled")
    if not backup.exists():
        try:
            os.link(path, backup)
        except OSError:   # no hard links on this file system
            shutil.copyfile(path, backup)
    save_atomic(data, path)
    load(path)   # reads back with weights_only=True
    return f"converted (original kept as {backup.name})"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m parl.training.convert_checkpoint", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("targets", nargs="+", type=Path, help="run dirs or .pt files")
    ap.add_argument("--yes", action="store_true", help="I trust these files: do not ask")
    args = ap.parse_args(argv)
    files = [f for t in args.targets for f in files_of(t)]
    missing = [f for f in files if not f.is_file()]
    if missing or not files:
        print(f"parl.training.convert_checkpoint: error: no such checkpoint: {missing[0] if missing else args.targets[0]}",
              file=sys.stderr)
        return 2
    print(WARNING, file=sys.stderr)
    if not args.yes:
        answer = input(f"Unpickle and convert {len(files)} file(s)? [y/N] ") if sys.stdin.isatty() else ""
        if answer.strip().lower() not in ("y", "yes"):
            print("parl.training.convert_checkpoint: not converted (pass --yes for files you trust)", file=sys.stderr)
            return 2
    failed = 0
    for f in files:
        try:
            print(f"{f}: {convert(f)}")
        except (CheckpointError, TypeError, RuntimeError, OSError) as e:
            failed += 1
            print(f"{f}: not converted: {e}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
