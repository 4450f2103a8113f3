"""The learner device (the run's `device` field), the same for every learner."""
from __future__ import annotations

DEVICES = ("auto", "cpu", "cuda")


def resolve_device(name: str):
    """The `device` field as a torch.device: auto -> cuda if a GPU is visible, else cpu."""
    import torch   # here: the config layer imports this module, and validating a config needs no torch
    if name not in DEVICES:
        raise ValueError(f"device={name!r}: allowed {DEVICES}")
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cuda" and not torch.cuda.is_available():
        raise ValueError("device='cuda' but torch sees no CUDA device")
    return torch.device(name)
