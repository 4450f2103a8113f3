"""TensorDictModule variants that write plain tensor outputs straight into the TensorDict.

tensordict 0.14.3's TensorDictModule passes every output through `TensorDict.from_any`, which,
for a plain tensor, falls through its type checks to `importlib.util.find_spec("pandas")`: a
file-system lookup per output per call. In a SAC update (actor + twin critics, ~28 outputs) that
was ~5 % of the update's wall time, and 8 lookups per evaluation decision. The semantics are
unchanged: anything that is not a plain tensor list still takes the library's path.
"""
from __future__ import annotations

import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictModule
from torchrl.modules import ValueOperator


class _TensorOutputs:
    def _write_to_tensordict(self, tensordict, tensors, tensordict_out=None, out_keys=None):
        if out_keys is None:
            out_keys = self.out_keys_source
        if len(tensors) != len(out_keys) or not all(isinstance(t, torch.Tensor) for t in tensors):
            return super()._write_to_tensordict(tensordict, tensors, tensordict_out, out_keys)
        if tensordict_out is None:
            if self.inplace is True:
                tensordict_out = tensordict
            else:
                tensordict_out = tensordict.empty() if self.inplace == "empty" else TensorDict()
        for key, value in zip(out_keys, tensors):
            if key != "_":
                tensordict_out.set(key, value)
        return tensordict_out


class TensorOutputModule(_TensorOutputs, TensorDictModule):
    """TensorDictModule without the per-output `from_any` lookup."""


class TensorOutputValueOperator(_TensorOutputs, ValueOperator):
    """ValueOperator without the per-output `from_any` lookup."""
