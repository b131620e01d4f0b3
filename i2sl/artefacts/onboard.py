"""The onboard controller: an exported F1 + F2 flown by numpy alone (no torch on this path).

It computes exactly what :class:`i2sl.policy.controller.LearnedController` computes (paper eq.
11-13 and the norm bound of eq. 5), in float32: lost or non-finite readings are replaced by the
lost value (sensitivity floor, zero angles; with ``sensor.messages`` the neighbour's message
cleared to 0 too, the follower's own state kept, a non-finite own value read as 0:
:func:`i2sl.policy.features.sanitize`), angles optionally encoded as cos/sin, every channel
standardised with the training statistics, F1 on the leader's window, F2 on each neighbour's
window (``set``: one shared network, mean over the neighbours whose newest reading arrived, or
under ``model.pooling=split`` / ``mean+sum`` the mean of its first 3 outputs plus the sum of its
last 3; ``paper``: one network over the concatenated windows, time-major), and the sum bounded to
vmax.

Speed (see :mod:`i2sl.bench.onboard`): one matmul per layer over all (follower x neighbour) rows
at once, float32, scratch buffers reused between calls of the same batch size (no allocation per
call beyond numpy's temporaries), and large batches cut into cache-sized chunks that can be
spread over worker threads (numpy releases the GIL inside its loops and BLAS calls).
"""

from __future__ import annotations

import math
import threading
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from i2sl.artefacts.controller_file import load_controller_file
from i2sl.artefacts.onboard_plans import FollowerPlan, Scratch, SetPlan, SetScratch, activation
from i2sl.artefacts.runner import ExportedRunner, check_channels
from i2sl.contracts.readings import (
    AZ,
    EL,
    OWN,
    RSS,
    VALID,
    ReadingWindow,
    channel_count,
    neighbour_index,
)
from i2sl.errors import UserError

LINK_CHANNELS = {"raw": 4, "sincos": 5}  # encoded link channels per reading (i2sl.policy.features)


class OnboardNet:
    """F1 and F2 of an exported controller file, as float32 numpy arrays.

    Attributes:
        kind: "set" or "paper".
        history, channels: window length H and encoded channels per reading.
        messages: readings carry the 8 message and own-state channels (``sensor.messages``).
        raw_channels: channels of a raw reading (4, or 12 with ``messages``).
        followers: swarm size the model was trained for (binding for ``paper``).
        floor_dbm: RSS of a lost reading [dBm].
        vmax_ms: the command bound recorded at export [m/s].
    """

    def __init__(self, arrays: dict[str, np.ndarray], meta: dict, source: str = "controller") -> None:
        try:
            model, layout = meta["model"], meta["layout"]
            self.kind = str(model["name"])
            self.encoding = str(layout["encoding"])
            self.history = int(layout["history"])
            self.followers = int(layout["followers"])
            self.floor_dbm = float(layout["floor_dbm"])
            self.activation_name = str(model["activation"])
            self.activation = activation(self.activation_name)
            self.layers = int(model["layers"])
            self.vmax_ms = float(meta["vmax_ms"])
            self.messages = bool(layout.get("messages", False))  # absent from the files of older models
            self.ekf = bool(layout.get("ekf", False))  # the relative filter's 3 channels (sensor.relative_ekf)
            self.relative_filter = str(layout.get("relative_filter", "ekf")) if self.ekf else None
            self.raw_channels = channel_count(self.messages, self.ekf)  # 4, 12 with the messages, 15 with the filter
            self.link = LINK_CHANNELS[self.encoding]  # encoded link channels; the 8 state ones follow as they are
            self.channels = self.link + self.raw_channels - (VALID + 1)
            self.pooling = str(model.get("pooling", "mean"))
            self.mean, self.std = arrays["mean"], arrays["std"]
            self.f1 = [(arrays[f"f1.w{i}"], arrays[f"f1.b{i}"]) for i in range(self.layers + 1)]
            self.f2 = [(arrays[f"f2.w{i}"], arrays[f"f2.b{i}"]) for i in range(self.layers + 1)]
        except (KeyError, TypeError, ValueError) as exc:
            raise UserError(f"{source}: controller file lacks or garbles {exc} (export it again)") from None
        if self.kind not in ("set", "paper"):
            raise UserError(f"{source}: unknown model kind {self.kind!r}")
        if str(model.get("received", "newest")) != "newest":  # ModelConfig.received=window is torch-only
            raise UserError(f"{source}: model.received={model.get('received')!r} is not implemented onboard "
                            "(the onboard controller averages over neighbours whose newest reading arrived)")
        if self.pooling not in ("mean", "split", "mean+sum"):
            raise UserError(f"{source}: model.pooling={self.pooling!r} is not implemented onboard "
                            "(mean, split and mean+sum are)")
        self.outputs = 6 if self.pooling in ("split", "mean+sum") else 3  # F2's outputs per neighbour
        k = self.followers - 1
        d1 = self.history * self.channels
        d2 = d1 if self.kind == "set" else d1 * k
        for name, layers, d in (("f1", self.f1, d1), ("f2", self.f2, d2)):
            for i, (w, b) in enumerate(layers):
                if w.ndim != 2 or w.shape[0] != d or b.shape != (w.shape[1],):
                    raise UserError(f"{source}: {name} layer {i} has shape {w.shape} / {b.shape}, expected ({d}, n) / (n,)")
                d = w.shape[1]
            want = self.outputs if name == "f2" and self.kind == "set" else 3
            if d != want:
                raise UserError(f"{source}: {name} ends with {d} outputs, expected {want}")
        if self.mean.shape != (self.channels,) or self.std.shape != (self.channels,):
            raise UserError(f"{source}: normalisation has shape {self.mean.shape}, expected ({self.channels},)")
        self.source = source
        # a lost reading clears the encoded link and message channels (the first `cleared`), never the own
        # state or the relative filter's estimate (raw channels 8 onwards, i2sl.contracts.readings.lost_mask)
        self.cleared = self.channels - (self.raw_channels - OWN.start if self.messages else 0)
        self.lost = np.zeros(self.cleared, np.float32)  # those channels of a lost reading (before standardisation)
        self.lost[RSS] = self.floor_dbm
        if self.encoding == "sincos":
            self.lost[1] = 1.0  # cos 0
        self.plan = SetPlan(self) if self.kind == "set" else None
        self._scratch: dict[tuple, object] = {}
        self._pool: ThreadPoolExecutor | None = None
        self._slots: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]] = {}

    def parameters(self) -> int:
        """Number of weights and biases of F1 and F2."""
        return int(sum(w.size + b.size for w, b in self.f1 + self.f2))

    def flops(self, neighbours: int) -> int:
        """Floating-point operations of one decision for K neighbours, from the layer shapes.

        2 per multiply-add and 1 per bias of every layer (F2 once per neighbour for ``set``);
        the input encoding, activations, the mean and the bound are not counted.
        """
        per = lambda layers: sum(2 * w.shape[0] * w.shape[1] + w.shape[1] for w, _ in layers)  # noqa: E731
        return int(per(self.f1) + (per(self.f2) * neighbours if self.kind == "set" else per(self.f2)))

    def _mlp(self, x: np.ndarray, layers: list, bufs: list, feature_major: bool = False) -> np.ndarray:
        """The MLP into preallocated buffers: ``x (rows, in) @ W (in, n)``, or feature-major
        ``W (n, in) @ x (in, rows)`` with biases (n, 1)."""
        last = len(layers) - 1
        for i, ((w, b), (o, tmp)) in enumerate(zip(layers, bufs, strict=True)):
            if feature_major:
                np.matmul(w, x, out=o)
            else:
                np.matmul(x, w, out=o)
            if b is not None:
                o += b
            if i < last:
                self.activation(o, tmp)
            x = o
        return x

    # -- the generic path (paper model, and the reference of the fast one) -------------------------

    def check_channels(self, readings: np.ndarray) -> None:
        """Refuse raw readings (..., C) whose channel count is not the model's (one line)."""
        check_channels(readings, self.raw_channels, self.source, self.messages, self.ekf)

    def _encode(self, r: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Standardised encoding ``out`` (..., C) of raw readings ``r`` (..., 4 or 12); returns (...,) ok."""
        ok = np.isfinite(r[..., :OWN.start]).all(axis=-1)  # the link and message channels decide
        ok &= r[..., VALID] > 0.5
        with np.errstate(invalid="ignore"):
            if self.encoding == "sincos":
                np.cos(r[..., AZ], out=out[..., 1])
                np.sin(r[..., AZ], out=out[..., 2])
                out[..., 0] = r[..., RSS]
                out[..., 3] = r[..., EL]
                out[..., 4] = r[..., VALID]
            else:
                out[..., :VALID + 1] = r[..., :VALID + 1]
            out[..., self.link:] = r[..., VALID + 1:]  # the message and own-state channels, as they are
        np.copyto(out[..., :self.cleared], self.lost, where=~ok[..., None])
        if self.messages:  # the own state survives a lost reading; a non-finite value reads 0
            own = out[..., self.cleared:]
            np.copyto(own, np.float32(0.0), where=~np.isfinite(own))
        out -= self.mean
        out /= self.std
        return ok

    def _heads_generic(self, leader: np.ndarray, neighbours: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        b, k = neighbours.shape[0], neighbours.shape[1]
        key = ("g", threading.get_ident(), b, k)
        s = self._scratch.get(key)
        if s is None:
            s = self._scratch[key] = Scratch(self, b, k)
        h, c = self.history, self.channels
        self.check_channels(leader)
        self.check_channels(neighbours)
        self._encode(leader, s.enc_lead)
        ok = self._encode(neighbours, s.enc_nb)  # (B, K, H)
        mig = self._mlp(s.enc_lead.reshape(b, h * c), self.f1, s.h1)
        if self.kind == "set":
            per = self._mlp(s.enc_nb.reshape(b * k, h * c), self.f2, s.h2).reshape(b, k, self.outputs)
            got = ok[:, :, -1].astype(np.float32)  # (B, K) newest reading received
            total = np.matmul(got[:, None, :], per[..., 3:])[:, 0] if self.outputs == 6 else None  # sum part
            got /= np.maximum(got.sum(axis=1, keepdims=True), 1.0)
            rey = np.matmul(got[:, None, :], per[..., :3], out=s.out[:, None, :])[:, 0]  # mean over received
            if total is not None:
                rey += total
        else:
            x = np.ascontiguousarray(s.enc_nb.transpose(0, 2, 1, 3)).reshape(b, -1)  # time-major (H, K, C)
            rey = self._mlp(x, self.f2, s.h2)
        return mig, rey

    # -- the fast path of the set model ------------------------------------------------------------

    def _set_commands(self, rt: np.ndarray, vmax_ms: float | None, keep: np.ndarray | None = None) -> np.ndarray:
        """(3, B) bounded commands (a scratch buffer) of feature-major raw windows.

        Args:
            rt: (C, H, S, B) raw readings (C = 4 or 12), any strides: channel, state, agent slot (0 the
                leader), decision.
            vmax_ms: the bound (default: the one recorded at export) [m/s].
            keep: (S - 1, B) float32 1/0, slots that may count as neighbours (0 for a follower's own
                slot: its reading of itself is never a neighbour); None: all.
        """
        plan = self.plan
        assert plan is not None
        _, h, s, b = rt.shape
        key = ("s", threading.get_ident(), s, b)
        sc = self._scratch.get(key)
        if sc is None:
            sc = self._scratch[key] = SetScratch(plan, s, b, h)
        raw = sc.raw  # (C, H, S, B)
        raw[...] = rt
        ok, fin = sc.ok, sc.fin
        np.isfinite(raw[0], out=ok)
        for c in range(1, len(plan.lost)):  # the link (and message) channels decide
            ok &= np.isfinite(raw[c], out=fin)
        ok &= np.greater(raw[VALID], 0.5, out=fin)
        np.logical_not(ok, out=sc.bad)
        for c, v in enumerate(plan.lost):  # lost or non-finite: the lost reading (i2sl.policy.features.sanitize)
            np.copyto(raw[c], v, where=sc.bad)
        plan.state_channels(raw, fin)  # with the messages: the own state kept, the state channels centred
        if plan.sincos:
            np.sin(raw[AZ], out=sc.sin)
            np.cos(raw[AZ], out=raw[AZ])
        mig = self._mlp(sc.lead, plan.f1, sc.h1, feature_major=True)  # (3, B)
        per = self._mlp(sc.nb, plan.f2, sc.h2, feature_major=True).reshape(self.outputs, s - 1, b)
        got = sc.got  # (K, B) newest reading received, weights of the mean
        np.copyto(got, ok[-1, 1:])
        if keep is not None:
            got *= keep
        a, tmp = sc.a, sc.tmp
        np.copyto(a, mig)
        if self.outputs == 6:  # split / mean+sum: the last 3 outputs add up over received neighbours
            for k in range(s - 1):
                np.multiply(per[3:, k], got[k], out=tmp)
                a += tmp
        got /= np.maximum(got.sum(axis=0), 1.0)
        for k in range(s - 1):  # mean over received neighbours (eq. 2-3 divide by |N_i|)
            np.multiply(per[:3, k], got[k], out=tmp)
            a += tmp
        if not np.isfinite(a).all():
            a[~np.isfinite(a)] = 0.0
        norm = sc.norm
        np.multiply(a[0], a[0], out=norm)
        norm += a[1] * a[1]
        norm += a[2] * a[2]
        np.sqrt(norm, out=norm)
        np.maximum(norm, np.float32(1e-12), out=norm)
        np.divide(np.float32(self.vmax_ms if vmax_ms is None else vmax_ms), norm, out=norm)
        np.minimum(norm, np.float32(1.0), out=norm)
        a *= norm
        return a

    # -- decisions ---------------------------------------------------------------------------------

    def heads(self, leader: np.ndarray, neighbours: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(migration (B, 3), reynolds (B, 3)) [m/s] from raw readings, as I2SLNet.forward.

        Args:
            leader: (B, H, C) readings of the leader (C = 4, or 12 with messages).
            neighbours: (B, K, H, C) readings of the other followers (ascending id).

        The returned arrays may be scratch buffers, overwritten by the next call of the same shape.
        """
        return self._heads_generic(leader, neighbours)

    def _bound(self, mig: np.ndarray, rey: np.ndarray, vmax_ms: float | None) -> np.ndarray:
        a = mig + rey
        if not np.isfinite(a).all():
            a[~np.isfinite(a)] = 0.0
        norm = np.sqrt(np.einsum("bi,bi->b", a, a))[:, None]
        vmax = np.float32(self.vmax_ms if vmax_ms is None else vmax_ms)
        a *= np.minimum(vmax / np.maximum(norm, np.float32(1e-12)), np.float32(1.0))
        return a

    def decide(self, leader: np.ndarray, neighbours: np.ndarray, vmax_ms: float | None = None) -> np.ndarray:
        """(B, 3) float32 commands [m/s]: F1 + F2, non-finite set to 0, norm bounded to vmax (a fresh array).

        Args as :meth:`heads`; ``vmax_ms`` defaults to the bound recorded at export.
        """
        if self.kind != "set":
            return self._bound(*self.heads(leader, neighbours), vmax_ms)
        self.check_channels(leader)
        self.check_channels(neighbours)
        r = np.concatenate([leader[None], np.moveaxis(neighbours, 1, 0)]).astype(np.float32, copy=False)
        return self.decide_slots(r, vmax_ms)

    def decide_slots(self, r: np.ndarray, vmax_ms: float | None = None, chunk: int = 2048,
                     threads: int = 1) -> np.ndarray:
        """(B, 3) float32 commands of slot-major windows ``r`` (S, B, H, C) (set model), slot 0 the leader.

        The batch is cut into chunks of ``chunk`` rows (cache-sized), spread over ``threads`` threads.
        """
        self.check_channels(r)
        b = r.shape[1]
        out = np.empty((b, 3), np.float32)

        def run(a: int) -> None:
            out[a:a + chunk] = self._set_commands(r[:, a:a + chunk].transpose(3, 2, 0, 1), vmax_ms).T

        starts = range(0, b, chunk)
        if threads <= 1:
            for a in starts:
                run(a)
            return out
        if self._pool is None or self._pool._max_workers != threads:
            self._pool = ThreadPoolExecutor(max_workers=threads, thread_name_prefix="i2sl-onboard")
        list(self._pool.map(run, starts))
        return out

    def slot_index(self, followers: int, own: int) -> tuple[np.ndarray, np.ndarray]:
        """Index arrays picking follower ``own``'s slot-major window (S, 1, H, C) out of its (H, N, C) readings."""
        key = (followers, own)
        if key not in self._slots:
            agents = [0] + [j for j in range(1, followers + 1) if j != own + 1]  # leader, then ascending
            self._slots[key] = (np.arange(self.history)[None, None, :], np.array(agents)[:, None, None])
        return self._slots[key]

    def decide_follower(self, readings: np.ndarray, own: int, vmax_ms: float | None = None) -> tuple[float, float, float]:
        """One follower's command [m/s] from its own readings (H, N, C): what one drone computes (set model).

        ``own`` is its follower index (agent ``own + 1``). Equal to :meth:`decide` up to float32
        rounding; returns (vx, vy, vz) as Python floats.
        """
        self.check_channels(readings)
        hi, ai = self.slot_index(readings.shape[1] - 1, own)
        key = ("f", threading.get_ident(), len(ai))
        p = self._scratch.get(key)
        if p is None:
            p = self._scratch[key] = FollowerPlan(self, len(ai))
        raw = p.raw
        raw[...] = readings[hi[0], ai[:, 0]]  # (S, H, C): the leader, then the other followers ascending
        ok = p.sanitise()  # (S, H) received and finite; lost readings replaced
        if p.sincos:
            np.sin(p.az, out=p.sin)
            np.cos(p.az, out=p.az)
        x = self._mlp(p.x, p.layers, p.bufs)
        got = ok[1:, -1]  # (K,) newest reading received
        n = max(int(np.count_nonzero(got)), 1)
        g = got.astype(np.float32)
        rx, ry, rz = (g @ x[1:, 3:6]).tolist()
        mx, my, mz = x[0, :3].tolist()
        vx, vy, vz = mx + rx / n, my + ry / n, mz + rz / n
        if self.outputs == 6:  # split / mean+sum: plus the sum of the last 3 outputs
            sx, sy, sz = (g @ x[1:, 6:9]).tolist()
            vx, vy, vz = vx + sx, vy + sy, vz + sz
        if not (math.isfinite(vx) and math.isfinite(vy) and math.isfinite(vz)):
            vx, vy, vz = (v if math.isfinite(v) else 0.0 for v in (vx, vy, vz))
        k = min(1.0, (self.vmax_ms if vmax_ms is None else vmax_ms) / max(math.sqrt(vx * vx + vy * vy + vz * vz), 1e-12))
        return vx * k, vy * k, vz * k


def slot_gather(followers: int) -> tuple[np.ndarray, np.ndarray]:
    """(1, F) follower and (S, F) agent indices: ``readings[:, fi, :, ai]`` of an (E, F, H, N, C)
    window is its slot-major form (S, F, E, H, C), slot 0 the leader, then the other followers."""
    agents = np.concatenate([np.zeros((followers, 1), int), neighbour_index(followers)], axis=1)  # (F, S)
    return np.arange(followers)[None, :], agents.T


def load_onboard_net(path: str | Path) -> OnboardNet:
    """The runner of an exported controller file (format, version and hash checked)."""
    arrays, meta = load_controller_file(path)
    return OnboardNet(arrays, meta, source=str(path))


class OnboardController(ExportedRunner):
    """An exported controller behind the readings interface: one numpy pass for all followers."""

    name = "exported"
    what = "exported controller"

    def __init__(self, net: OnboardNet, vmax_ms: float, name: str = "exported", chunk: int = 4096) -> None:
        self.net = net
        self.vmax = vmax_ms
        self.history = net.history
        self.kind, self.followers, self.floor_dbm = net.kind, net.followers, net.floor_dbm
        self.messages, self.raw_channels, self.source = net.messages, net.raw_channels, net.source
        self.relative_filter = net.relative_filter
        self.name = name
        self.chunk = chunk
        self._keep: dict[tuple[int, int], np.ndarray] = {}

    @classmethod
    def open(cls, path: Path, *, vmax_ms: float, name: str) -> OnboardController:
        """The runner of a controller file (format, version and sha256 checked)."""
        return cls(load_onboard_net(path), vmax_ms, name=name)

    def decide_window(self, window: ReadingWindow) -> np.ndarray:
        """(E, F, 3) setpoints [m/s], finite and bounded by vmax whatever the readings hold."""
        e, f, h, _, c = window.readings.shape  # (E, F, H, N, C)
        if self.net.kind != "set":
            lead, nb = window.rows()  # (B, H, C), (B, F-1, H, C): the other followers ascending
            return self.net.decide(lead, nb, self.vmax).reshape(e, f, 3).astype(np.float64)
        # set model: the window's agent axis is the slot axis as it comes (no gather); each
        # follower's own slot is masked out of the neighbour mean (it is never its own neighbour)
        r = np.ascontiguousarray(window.readings, dtype=np.float32).reshape(e * f, h, -1, c)  # (B, H, N, C)
        per = max(1, self.chunk // f) * f  # rows per chunk: whole worlds
        if window.ids is not None:  # the k strongest: slot 0 the leader, then k neighbours (no own slot)
            out = np.empty((e * f, 3))
            for a in range(0, e * f, per):
                out[a:a + per] = self.net._set_commands(r[a:a + per].transpose(3, 1, 2, 0), self.vmax).T
            return out.reshape(e, f, 3)
        if (f, per) not in self._keep:
            own = np.arange(per) % f + 1  # (B,) agent id of each row's follower
            self._keep[(f, per)] = (np.arange(1, f + 1)[:, None] != own[None, :]).astype(np.float32)  # (F, B)
        out = np.empty((e * f, 3))
        for a in range(0, e * f, per):
            rows = min(per, e * f - a)
            keep = self._keep[(f, per)][:, :rows]
            out[a:a + rows] = self.net._set_commands(r[a:a + rows].transpose(3, 1, 2, 0), self.vmax, keep).T
        return out.reshape(e, f, 3)
