"""fwvr.torch: fwvr.Projector as PyTorch autograd functions (the optional extra fwvr[torch]).

    import torch, fwvr, fwvr.torch
    p = fwvr.Projector((nz, ny, nx), spacing, views, size=256)
    x = torch.zeros(nz, ny, nx, requires_grad=True)
    loss = ((fwvr.torch.project(p, x) - target) ** 2).sum()
    loss.backward()          # x.grad = Pᵀ (2 (P x - target)), the projector's exact transpose

project(p, x) takes (nz, ny, nx) or a batch (B, nz, ny, nx) and gives (N, H, W) or
(B, N, H, W); its vector-Jacobian product with respect to the volume is p.adjoint, so gradients
are exact (to float rounding) rather than those of a differentiable approximation.
backproject(p, y) is Pᵀ with P as its gradient. CPU tensors only: the projector computes on
its OpenCL device from host memory, and a CUDA tensor is refused (move it with .cpu()).
"""
from __future__ import annotations

try:
    import torch as _torch
except ImportError as _e:  # pragma: no cover - exercised only without torch
    raise ImportError("fwvr.torch needs PyTorch: pip install 'fwvr[torch]' (or pip install torch)") from _e

from ._fwvr import UsageError
from .projector import Projector

__all__ = ["project", "backproject"]


def _check(t, name: str):
    if not isinstance(t, _torch.Tensor):
        raise UsageError(f"{name} must be a torch.Tensor (got {type(t).__name__}); use Projector.forward for arrays")
    if t.device.type != "cpu":
        raise UsageError(f"{name} is on device '{t.device}': fwvr.torch takes CPU tensors (move it with .cpu())")
    if t.is_complex() or not t.dtype.is_floating_point:
        raise UsageError(f"{name} has dtype {t.dtype}: give a real floating-point tensor")


def _apply(fn, t, shape, out_shape):
    """fn over `t` of `shape` or a batch (B, *shape), as float32, back in t's dtype."""
    batched = t.dim() == len(shape) + 1
    if tuple(t.shape[1:] if batched else t.shape) != tuple(shape):
        raise UsageError(f"a tensor of shape {tuple(t.shape)}: the projector needs {tuple(shape)} or (B, "
                         f"{', '.join(str(s) for s in shape)})")
    src = t.detach().to(_torch.float32).contiguous()
    if not batched:
        return _torch.from_numpy(fn(src.numpy())).to(t.dtype)
    return _torch.stack([_torch.from_numpy(fn(s.numpy())) for s in src]).to(t.dtype)


class _Project(_torch.autograd.Function):
    @staticmethod
    def forward(ctx, x, projector):
        ctx.projector = projector
        return _apply(projector.forward, x, projector.shape, projector.image_shape)

    @staticmethod
    def backward(ctx, grad):
        p = ctx.projector
        return _apply(p.adjoint, grad, p.image_shape, p.shape), None


class _Backproject(_torch.autograd.Function):
    @staticmethod
    def forward(ctx, y, projector):
        ctx.projector = projector
        return _apply(projector.adjoint, y, projector.image_shape, projector.shape)

    @staticmethod
    def backward(ctx, grad):
        p = ctx.projector
        return _apply(p.forward, grad, p.shape, p.image_shape), None


def project(projector: Projector, x: "_torch.Tensor") -> "_torch.Tensor":
    """P x with autograd: (nz, ny, nx) → (N, H, W), or a batch (B, nz, ny, nx) → (B, N, H, W)."""
    _check(x, "fwvr.torch.project: x")
    return _Project.apply(x, projector)


def backproject(projector: Projector, y: "_torch.Tensor") -> "_torch.Tensor":
    """Pᵀ y with autograd: (N, H, W) → (nz, ny, nx), or batched."""
    _check(y, "fwvr.torch.backproject: y")
    return _Backproject.apply(y, projector)
