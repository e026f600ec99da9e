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

__all__ = ["project", "backproject", "project_pose", "rotvec_to_matrix"]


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


def rotvec_to_matrix(w):
    """exp([w]x) for rotation vectors w (..., 3), radians (Rodrigues), as float64 NumPy."""
    import numpy as np

    w = np.asarray(w, np.float64)
    angle = np.linalg.norm(w, axis=-1, keepdims=True)
    k = np.where(angle > 0, w / np.where(angle > 0, angle, 1), 0.0)
    kx = np.zeros(w.shape[:-1] + (3, 3))
    kx[..., 0, 1], kx[..., 0, 2], kx[..., 1, 2] = -k[..., 2], k[..., 1], -k[..., 0]
    kx[..., 1, 0], kx[..., 2, 0], kx[..., 2, 1] = k[..., 2], -k[..., 1], k[..., 0]
    a = angle[..., None]
    return np.eye(3) + np.sin(a) * kx + (1 - np.cos(a)) * kx @ kx


def _left_jacobian(w):
    """J_l(w) of the rotation exponential: exp(w + δ) = exp(J_l(w) δ) exp(w) to first order."""
    import numpy as np

    w = np.asarray(w, np.float64)
    out = np.empty(w.shape[:-1] + (3, 3))
    for idx in np.ndindex(*w.shape[:-1]):
        v = w[idx]
        t = float(np.linalg.norm(v))
        kx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
        if t < 1e-8:
            out[idx] = np.eye(3) + 0.5 * kx
        else:
            out[idx] = np.eye(3) + (1 - np.cos(t)) / t**2 * kx + (t - np.sin(t)) / t**3 * kx @ kx
    return out


class _ProjectPose(_torch.autograd.Function):
    @staticmethod
    def forward(ctx, x, rotvec, translation, projector, rotation0, isocenter0):
        import numpy as np

        w = rotvec.detach().double().numpy()
        rot = rotvec_to_matrix(w) @ rotation0
        iso = isocenter0 + translation.detach().double().numpy()
        xa = x.detach().to(_torch.float32).contiguous().numpy()
        images = projector.project(xa, rotations=rot, isocenters=iso)
        ctx.projector, ctx.rot, ctx.iso, ctx.w = projector, rot, iso, w
        ctx.dtypes = (x.dtype, rotvec.dtype, translation.dtype)
        ctx.volume, ctx.volume_set = xa, projector._volume_set
        return _torch.from_numpy(np.ascontiguousarray(images)).to(x.dtype)

    @staticmethod
    def backward(ctx, grad):
        import numpy as np

        p = ctx.projector
        c = grad.detach().to(_torch.float32).contiguous().numpy()
        gx = gw = gt = None
        if ctx.needs_input_grad[1] or ctx.needs_input_grad[2]:
            if p._volume_set != ctx.volume_set:  # another volume was set since this forward
                ctx.volume_set = p._set_volume(ctx.volume)
            g = p.pose_vjp(c, rotations=ctx.rot, isocenters=ctx.iso)  # left-perturbation gradients
            # d/dw of exp(w)·R0 at w: the left gradient through J_l(w)ᵀ.
            gw_np = np.einsum("nji,nj->ni", _left_jacobian(ctx.w), g[:, :3])
            gw = _torch.from_numpy(gw_np).to(ctx.dtypes[1])
            gt = _torch.from_numpy(np.ascontiguousarray(g[:, 3:])).to(ctx.dtypes[2])
        if ctx.needs_input_grad[0]:
            gx = _torch.from_numpy(p.backproject(c, rotations=ctx.rot, isocenters=ctx.iso)).to(ctx.dtypes[0])
        return gx, gw, gt, None, None, None


def project_pose(projector: Projector, x, rotvec, translation, rotation0=None, isocenter0=None):
    """Images of volume x at poses (N, H, W), differentiable in x, rotvec and translation.

    View i is rotation exp([rotvec_i]x) · rotation0_i (rotation0: (N, 3, 3), columns v, u, d as
    Projector.project; default: the projector's own views) about isocenter0_i + translation_i
    (isocenter0 (N, 3), default: the volume's world centre). rotvec, translation: (N, 3) tensors
    in radians and world units. Gradients: the volume's through the transpose at those poses, the
    pose's analytically through the spectrum (Projector.pose_vjp, mapped to rotvec through the
    rotation exponential's Jacobian)."""
    import numpy as np

    _check(x, "fwvr.torch.project_pose: x")
    _check(rotvec, "fwvr.torch.project_pose: rotvec")
    _check(translation, "fwvr.torch.project_pose: translation")
    n = rotvec.shape[0]
    if tuple(rotvec.shape) != (n, 3) or tuple(translation.shape) != (n, 3):
        raise UsageError(f"fwvr.torch.project_pose: rotvec and translation must be (N, 3), got "
                         f"{tuple(rotvec.shape)} and {tuple(translation.shape)}")
    if tuple(x.shape) != tuple(projector.shape):
        raise UsageError(f"fwvr.torch.project_pose: x has shape {tuple(x.shape)}, the projector needs "
                         f"{tuple(projector.shape)}")
    if rotation0 is None:
        rotation0 = projector._view_rotations()
    rotation0 = np.asarray(rotation0, np.float64).reshape(n, 3, 3)
    if isocenter0 is None:
        isocenter0 = np.tile(projector.world_centre, (n, 1))
    isocenter0 = np.asarray(isocenter0, np.float64).reshape(n, 3)
    return _ProjectPose.apply(x, rotvec, translation, projector, rotation0, isocenter0)
