"""fwvr.Projector: the FVR projection P of a fixed grid and views, and its exact transpose Pᵀ.

    import numpy as np, fwvr
    p = fwvr.Projector((113, 256, 256), spacing=(1, 1, 2), views=[(90, a) for a in range(0, 180, 2)],
                       size=256, tol=1e-3)
    y = p.forward(x)      # (N, H, W) images of the (nz, ny, nx) volume x
    z = p.adjoint(y)      # (nz, ny, nx): Pᵀ y, the exact transpose of forward as implemented

<P x, y> = <x, Pᵀ y> holds to float rounding (about 1e-7 relative) for every kernel, grid and
view; see docs/projector.md. Arrays come in as NumPy arrays, PyTorch CPU tensors, DLPack
exporters on the CPU (JAX, ...) or anything NumPy can read (the buffer protocol); C-contiguous
float32 input is used without a copy. Results are NumPy arrays, or PyTorch tensors when the
input was one.
"""
from __future__ import annotations

import numpy as _np

from ._fwvr import UsageError, Volume, _Projector

__all__ = ["Projector"]


def _is_torch(a) -> bool:
    return type(a).__module__.split(".")[0] == "torch"


def _as_float32(a, name: str, shape: tuple):
    """`a` as a C-contiguous float32 array of `shape` (no copy when it already is one)."""
    if _is_torch(a):
        if a.device.type != "cpu":
            raise UsageError(f"{name} is on device '{a.device}': fwvr.Projector takes CPU tensors "
                             f"(move it with .cpu())")
        if a.is_complex() or a.dtype == __import__("torch").bool:
            raise UsageError(f"{name} has dtype {a.dtype}: give real values (float32 is used as is)")
        a = a.detach()
        if a.dtype != __import__("torch").float32:
            a = a.float()
        a = a.contiguous().numpy()
    else:
        if not isinstance(a, _np.ndarray) and hasattr(a, "__dlpack__"):
            # DLPack first (JAX, CuPy, ...): NumPy reads a CPU DLPack capsule without a copy; a
            # device array is refused by name instead of being copied behind the caller's back.
            device = a.__dlpack_device__()[0] if hasattr(a, "__dlpack_device__") else 1
            if device != 1:  # kDLCPU
                raise UsageError(f"{name} lives on DLPack device type {device}: fwvr.Projector takes CPU "
                                 f"arrays (copy it to the host first)")
            a = _np.from_dlpack(a)
        a = _np.asarray(a)
        if a.dtype.kind not in "fiu":
            raise UsageError(f"{name} has dtype {a.dtype}: give real values (float32 is used as is)")
        a = _np.ascontiguousarray(a, dtype=_np.float32)
    if tuple(a.shape) != tuple(shape):
        raise UsageError(f"{name} has shape {tuple(a.shape)}, the projector needs {tuple(shape)}")
    return a


def _like(result, template):
    if _is_torch(template):
        import torch

        return torch.from_numpy(result)
    return result


class Projector:
    """P (volume → images) and its exact transpose Pᵀ for one grid, one set of views, one plan.

    Projector(shape, spacing=1.0, views, *, size=None, pixel=None, tol=None, kernel=None, pad=None,
              origin=None, direction=None, device=None, mask=True)
      shape      (nz, ny, nx) of the volumes, as fwvr.Volume's arrays.
      spacing    (sx, sy, sz) or one number; origin, direction: as fwvr.Volume (world LPS).
      views      (theta, phi) pairs in degrees, an (N, 2) array (as Renderer.render_many).
      size, pixel  the image geometry (as Renderer.render; default: no view clipped).
      tol, kernel, pad  as fwvr.Renderer: the planner picks kernel and padding for tol (1e-3).
      mask       zero the images outside the volume's shadow (as every renderer); its transpose
                 is the same 0/1 mask.
    forward(x) -> (N, H, W) float32; adjoint(y) -> (nz, ny, nx) float32; out= fills an array in place.
    Not linear in the volume, so not offered here: int16 spectra, crop, taper.
    """

    def __init__(self, shape, spacing=1.0, views=None, *, size=None, pixel=None, tol=None, kernel=None,
                 pad=None, origin=None, direction=None, device=None, mask: bool = True):
        if views is None:
            raise UsageError("Projector: views is required ((theta, phi) pairs in degrees, shape (N, 2))")
        # What a pickle holds: the inputs, so a receiver (a spawn worker) rebuilds the same plan.
        self._args = dict(shape=tuple(shape), spacing=spacing, views=_np.asarray(views, _np.float64).copy(), size=size,
                          pixel=pixel, tol=tol, kernel=kernel, pad=pad, origin=origin, direction=direction,
                          mask=bool(mask), device=None if device is None else device.name)
        try:
            dims = tuple(int(n) for n in shape)
        except TypeError:
            raise UsageError(f"Projector: shape must be three sizes (nz, ny, nx), got {shape!r}") from None
        if len(dims) != 3 or min(dims) < 2:
            raise UsageError(f"Projector: shape must be three sizes (nz, ny, nx), each >= 2, got {shape!r}")
        grid = Volume(_np.zeros(dims, _np.float32), spacing=spacing, origin=origin, direction=direction)
        self._views = _np.asarray(views, _np.float64)
        corner = _np.array(grid.origin, _np.float64)
        far = _np.array([(n - 1) * s for n, s in zip(dims[::-1], grid.spacing)])
        #: The volume's world centre (the default isocentre): origin + D·diag(s)·(N − 1)/2.
        self.world_centre = corner + _np.asarray(grid.direction) @ (far / 2)
        self._p = _Projector(grid, views, size=size, pixel=pixel, tol=tol, kernel=kernel, pad=pad, device=device,
                             mask=bool(mask))
        # Counts the spectra set (forward, project(x)): fwvr.torch's backward sets its forward's
        # volume again only when another one came in between.
        self._volume_set = 0

    def __getstate__(self):
        return self._args

    def __setstate__(self, state):
        # The plan is rebuilt from the same inputs; the volume is not part of the operator (the
        # first forward() sets it).
        args = dict(state)
        if args.get("device") is not None:
            from ._fwvr import Device

            args["device"] = Device(args["device"])
        self.__init__(**args)

    def _set_volume(self, x) -> int:
        """The spectrum of the float32 volume x; returns its count (see _volume_set)."""
        self._p.set_volume(x)
        self._volume_set += 1
        return self._volume_set

    def _view_rotations(self):
        """The projector's (theta, phi) views as rotations, columns (v, u, d)."""
        t, p = _np.radians(self._views[:, 0]), _np.radians(self._views[:, 1])
        d = _np.stack([_np.sin(t) * _np.cos(p), _np.sin(t) * _np.sin(p), _np.cos(t)], axis=1)
        u = _np.stack([-_np.sin(p), _np.cos(p), _np.zeros_like(p)], axis=1)
        v = _np.cross(u, d)
        return _np.stack([v, u, d], axis=2)

    @property
    def shape(self) -> tuple:
        """(nz, ny, nx) of the volumes."""
        return self._p.shape

    @property
    def image_shape(self) -> tuple:
        """(N, H, W) of the images."""
        return self._p.image_shape

    @property
    def plan(self) -> dict:
        """The plan (kernel, padding, predicted error), as Renderer.plan."""
        return self._p.plan

    @property
    def timings(self) -> dict:
        """The last call's milliseconds: spectrum_ms, render_ms (forward); image_ms, spread_ms,
        volume_ms (adjoint); total_ms."""
        return self._p.timings

    def forward(self, x, out=None):
        """P x: the (N, H, W) float32 images of the (nz, ny, nx) volume x."""
        xa = _as_float32(x, "Projector.forward: x", self.shape)
        res = _np.empty(self.image_shape, _np.float32) if out is None else out
        self._p.forward(xa, _out_array(res, "Projector.forward: out", self.image_shape))
        self._volume_set += 1
        return res if out is not None else _like(res, x)

    __call__ = forward

    def project(self, x=None, *, rotations=None, isocenters=None):
        """The (N, H, W) images at other poses, of volume x (None: the last forward's volume).

        rotations (N, 3, 3): columns (v, u, d) = the image rows' direction, the columns' and the
        beam, world LPS (the identity is theta = phi = 0, as Renderer.render_many's rotations=);
        isocenters (N, 3) world points the image centres' rays pass through. None: the projector's
        own views (and the volume's world centre)."""
        if x is not None:
            self._set_volume(_as_float32(x, "Projector.project: x", self.shape))
        res = self._p.project(rotations, isocenters)
        return _like(res, x) if x is not None else res

    def backproject(self, y, *, rotations=None, isocenters=None):
        """The transpose of project() at those poses: (N, H, W) images → (nz, ny, nx)."""
        n = len(rotations) if rotations is not None else (len(isocenters) if isocenters is not None
                                                            else self.image_shape[0])
        ya = _as_float32(y, "Projector.backproject: y", (n,) + tuple(self.image_shape[1:]))
        res = _np.empty(self.shape, _np.float32)
        self._p.backproject(ya, rotations, isocenters, res)
        return _like(res, y)

    def pose_vjp(self, y, *, rotations=None, isocenters=None):
        """Pose gradients: (N, 6) float64, row i = d<y_i, I_i>/d(w, t) for the image I_i of the last
        forward's (or project's) volume at pose i: w (columns 0-2) a rotation vector in radians
        about the world axes applied to the pose's basis about its isocentre, t (columns 3-5) a
        translation of the isocentre in world units, both at w = t = 0. y: (N, H, W) cotangents
        (e.g. dLoss/dImage). Taken analytically through the spectrum (docs/projector.md)."""
        n = len(rotations) if rotations is not None else (len(isocenters) if isocenters is not None
                                                            else self.image_shape[0])
        shape = (n,) + tuple(self.image_shape[1:])
        ya = _as_float32(y, "Projector.pose_vjp: y", shape)
        res = self._p.pose_vjp(ya, rotations, isocenters)
        return _like(res, y)

    def adjoint(self, y, out=None):
        """Pᵀ y: the (nz, ny, nx) float32 transpose of forward applied to the (N, H, W) images y."""
        ya = _as_float32(y, "Projector.adjoint: y", self.image_shape)
        res = _np.empty(self.shape, _np.float32) if out is None else out
        self._p.adjoint(ya, _out_array(res, "Projector.adjoint: out", self.shape))
        return res if out is not None else _like(res, y)


def _out_array(out, name: str, shape: tuple):
    a = out.numpy() if _is_torch(out) else out
    if not isinstance(a, _np.ndarray) or a.dtype != _np.float32 or not a.flags.c_contiguous or \
            not a.flags.writeable:
        raise UsageError(f"{name} must be a writable C-contiguous float32 array of shape {tuple(shape)}")
    if tuple(a.shape) != tuple(shape):
        raise UsageError(f"{name} has shape {tuple(a.shape)}, the projector needs {tuple(shape)}")
    return a
