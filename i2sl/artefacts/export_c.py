"""The C export format: an exported controller file as one C99 ``.h``/``.c`` pair (issue 18, item 2).

For a flight controller's microcontroller: float32, ``const`` weights, no heap, no global that
changes, nothing beyond ``<math.h>`` and ``<stdint.h>``. One documented entry point,
``i2sl_decide``, takes one follower's window in the numpy runner's slot layout (slot 0 the
leader, then the other followers or the k strongest) and writes its bounded setpoint; it computes
what :mod:`i2sl.artefacts.onboard` computes (lost or non-finite readings replaced by the lost value,
cos/sin encoding, standardisation, F1, F2, the pooling over the received neighbours, the vmax
bound). ``I2SL_CHANNELS`` is 4, or 12 for a model trained with ``sensor.messages`` (the
neighbour's message and the follower's own state: :mod:`i2sl.contracts.readings`); the code of a
4-channel model is what it was before the messages existed, byte for byte. ``i2sl_decide_batch`` loops it over many followers (the host-side check and
``controller=c``).
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

from i2sl.artefacts.export_format import ExportFormat, ExportRequest, net_facts
from i2sl.artefacts.layout import C_HEADER, C_LIBRARY, C_SOURCE, c_dir
from i2sl.atomic import compile_shared_library, write_text_atomic
from i2sl.contracts.readings import OWN
from i2sl.errors import UserError

CFLAGS = ("-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic")
ACTIVATIONS = {"relu": "v > 0.0f ? v : 0.0f", "tanh": "tanhf(v)", "sigmoid": "1.0f / (1.0f + expf(-v))",
               "silu": "v / (1.0f + expf(-v))"}


def _literal(v: float) -> str:
    """One float32 constant: 9 significant digits, always with a point or an exponent."""
    t = f"{v:.9g}"
    return f"{t if any(ch in t for ch in '.e') else t + '.0'}f"


def _floats(a: np.ndarray) -> str:
    """A C initialiser of float32 values that round-trip exactly (9 significant digits)."""
    flat = np.asarray(a, dtype=np.float32).ravel()
    if not np.isfinite(flat).all():
        raise UserError("the controller holds non-finite weights: it cannot be written as C")
    items = [_literal(float(v)) for v in flat]
    return ",\n".join("    " + ", ".join(items[i:i + 6]) for i in range(0, len(items), 6))


def _layers(prefix: str, layers: list[tuple[np.ndarray, np.ndarray]]) -> tuple[str, list[tuple[int, int]]]:
    out, dims = [], []
    for i, (w, b) in enumerate(layers):
        n_in, n_out = w.shape
        dims.append((n_in, n_out))
        out.append(f"static const float {prefix}_W{i}[{n_in * n_out}] = {{ /* ({n_in}, {n_out}) row-major: x @ W */\n"
                   f"{_floats(w)}\n}};\nstatic const float {prefix}_B{i}[{n_out}] = {{\n{_floats(b)}\n}};\n")
    return "\n".join(out), dims


def _mlp_call(prefix: str, dims: list[tuple[int, int]], x: str, y: str) -> str:
    """C statements: the MLP of ``prefix`` from ``x`` into ``y`` through the two scratch buffers."""
    lines, src = [], x
    for i, (n_in, n_out) in enumerate(dims):
        last = i == len(dims) - 1
        dst = y if last else f"buf{i % 2}"
        lines.append(f"    dense({src}, {n_in}, {prefix}_W{i}, {prefix}_B{i}, {n_out}, {dst}, {0 if last else 1});")
        src = dst
    return "\n".join(lines)


# The header's description of the channels: the 4 link channels, and with the messages the 8 after them.
LINK_DOC = """ * 1 azimuth [rad, world frame], 2 elevation [rad], 3 valid (1 received, 0 lost). A lost or
 * non-finite reading is replaced by the lost value (RSS {floor:g} dBm, zero angles)."""
MESSAGES_DOC = """ * 1 azimuth [rad, world frame; 0 for a range-only radio], 2 elevation [rad], 3 valid (1 received,
 * 0 lost); 4..7 the neighbour's message (vx [m/s], vy [m/s], yaw rate [rad/s], height [m]);
 * 8..11 the follower's own state (vx [m/s], vy [m/s], yaw rate [rad/s], height [m]), the same in
 * every slot. A reading whose channels 0..7 are not all finite, or not valid, is replaced by the
 * lost value (RSS {floor:g} dBm, zero angles and message); channels 8..11 are kept, a non-finite
 * one reads 0 (sensor.messages, i2sl.contracts.readings)."""
FILTER_DOC = """
 * 12..14 the follower's relative filter on that agent (sensor.relative_filter={name}): its x, y
 * relative to the follower [m, world frame] and their σ [m]. The firmware runs that filter ahead
 * of this network ({port}); like the own state, kept when the reading is lost."""
FILTER_PORTS = {"ekf": "its C port: i2sl/estimation/c_src/relative_ekf.c", "gsf": "no C port of it in i2sl yet"}


def _encode_fn(net: object) -> str:
    """The C function ``encode``: one raw reading into its standardised encoding (i2sl.policy.features)."""
    sincos = net.encoding == "sincos"
    link = ("""    e[0] = r[0]; e[1] = cosf(r[1]); e[2] = sinf(r[1]); e[3] = r[2]; e[4] = r[3];""" if sincos
            else """    e[0] = r[0]; e[1] = r[1]; e[2] = r[2]; e[3] = r[3];""")
    if not net.messages:
        return f"""/* The standardised encoding of one reading; returns 1 if it was received and finite. */
static int encode(const float raw[4], float e[I2SL_ENC]) {{
    const float *r = raw;
    int ok = isfinite(raw[0]) && isfinite(raw[1]) && isfinite(raw[2]) && isfinite(raw[3]) && raw[3] > 0.5f;
    int t;
    if (!ok) r = LOST;
{link}
    for (t = 0; t < I2SL_ENC; ++t) e[t] = (e[t] - MEAN[t]) / STD[t];
    return ok;
}}"""
    first = 5 if sincos else 4  # the encoded index of the message's first channel
    kept = net.raw_channels - OWN.start  # the own state (4), and with the relative filter its estimate (3)
    return f"""/* The standardised encoding of one reading; returns 1 if it was received and finite. Channels
 * 0..7 decide and are replaced by LOST when it was not; channels 8..{net.raw_channels - 1} are kept (0 if not finite). */
static int encode(const float raw[I2SL_CHANNELS], float e[I2SL_ENC]) {{
    const float *r = raw;
    int ok = raw[3] > 0.5f;
    int t;
    for (t = 0; t < {OWN.start}; ++t) ok = ok && isfinite(raw[t]);
    if (!ok) r = LOST;
{link}
    for (t = 0; t < 4; ++t) e[{first} + t] = r[4 + t];
    for (t = 0; t < {kept}; ++t) e[{first + 4} + t] = isfinite(raw[{OWN.start} + t]) ? raw[{OWN.start} + t] : 0.0f;
    for (t = 0; t < I2SL_ENC; ++t) e[t] = (e[t] - MEAN[t]) / STD[t];
    return ok;
}}"""


def _filter_doc(net: object) -> str:
    """The header's lines on channels 12..14 (a model reading the relative filter), else nothing."""
    if not net.ekf:
        return ""
    return FILTER_DOC.format(name=net.relative_filter, port=FILTER_PORTS.get(net.relative_filter, "a user filter"))


def _filter_define(net: object) -> str:
    """``#define I2SL_RELATIVE_FILTER "<name>"`` for a model reading the relative filter, else nothing."""
    return f'\n#define I2SL_RELATIVE_FILTER "{net.relative_filter}"' if net.ekf else ""


def c_sources(net: object, *, source_sha256: str, radio: str, slots: int | None = None) -> tuple[str, str]:
    """``(header, source)`` of the controller (an :class:`i2sl.artefacts.onboard.OnboardNet`).

    Args:
        slots: reading slots of the entry point, the leader's included (default: the swarm size it
            was trained at, i.e. 1 + its followers - 1; fixed for a ``paper`` network).
    """
    h, c = net.history, net.channels
    k_max = (slots - 1) if slots is not None and net.kind == "set" else net.followers - 1
    if k_max < 1:
        raise UserError(f"slots={slots}: needs the leader's slot and at least one neighbour's")
    f1, d1 = _layers("F1", net.f1)
    f2, d2 = _layers("F2", net.f2)
    width = max(n for _, n in d1 + d2)
    d_f2 = d2[0][0]
    header = f"""/* i2sl onboard controller, generated by `i2sl export format=c`; do not edit.
 *
 * Model: {net.kind}, {len(net.f1) - 1} hidden layers of {d1[0][1]} ({net.activation_name}), pooling {net.pooling},
 * {net.parameters()} float32 parameters. Trained with {net.followers} followers, radio {radio}.
 * Source controller file sha256: {source_sha256}
 *
 * Layout: readings is (1 + neighbours, I2SL_HISTORY, I2SL_CHANNELS) float32, contiguous: reading
 * (slot, h, channel) at readings[(slot * I2SL_HISTORY + h) * I2SL_CHANNELS + channel], so a caller's
 * float r[I2SL_SLOTS][I2SL_HISTORY][I2SL_CHANNELS] is passed as &r[0][0][0] (C99: no cast; see
 * docs/onboard.md). Slot 0 is the leader; slots 1..neighbours are the
 * other followers (ascending id) or the k strongest, never the follower itself. h = 0 is the
 * oldest of I2SL_HISTORY states, h = I2SL_HISTORY - 1 the newest. Channels: 0 RSS [dBm],
{(MESSAGES_DOC if net.messages else LINK_DOC).format(floor=net.floor_dbm)}{_filter_doc(net)}
 * Units out: command[3] = (vx, vy, vz) [m/s], norm bounded by I2SL_VMAX_MS.
 * C99, no heap, no mutable globals; needs only <math.h> and <stdint.h>.
 */
#ifndef I2SL_CONTROLLER_H
#define I2SL_CONTROLLER_H

#include <stdint.h>

#define I2SL_HISTORY {h}
#define I2SL_SLOTS {k_max + 1}
#define I2SL_CHANNELS {net.raw_channels}
#define I2SL_VMAX_MS {_literal(float(net.vmax_ms))}
#define I2SL_FLOOR_DBM {_literal(float(net.floor_dbm))} /* RSS of a lost reading: the sensor sensitivity it was trained with */
#define I2SL_TRAINED_FOLLOWERS {net.followers}
#define I2SL_KIND_{net.kind.upper()} 1
#define I2SL_MODEL_SHA256 "{source_sha256}"{_filter_define(net)}

/* One follower's decision. neighbours: the slots 1..neighbours that hold neighbour readings
 * ({'1..I2SL_SLOTS - 1' if net.kind == 'set' else 'exactly I2SL_SLOTS - 1: a paper network'}). Returns 0, or -1 if neighbours is out of range
 * (command is then zero). */
int i2sl_decide(const float *readings, int32_t neighbours, float command[3]);

/* i2sl_decide for batch followers: readings (batch, 1 + neighbours, I2SL_HISTORY, {net.raw_channels}) contiguous,
 * commands (batch, 3). Returns the number of decisions that failed. */
int32_t i2sl_decide_batch(const float *readings, int32_t batch, int32_t neighbours, float *commands);

#endif
"""
    mean, std = _floats(net.mean), _floats(net.std)
    # the hidden layers alternate between two buffers; one hidden layer uses only the first
    buffers = ("    float buf0[I2SL_WIDTH], buf1[I2SL_WIDTH];\n" if max(len(d1), len(d2)) > 2
               else "    float buf0[I2SL_WIDTH];\n")
    cleared = OWN.start if net.messages else 4  # the channels a lost reading clears
    lost = _floats(np.array([net.floor_dbm] + [0.0] * (cleared - 1), np.float32))
    if net.kind == "set":
        outputs = net.outputs
        body = f"""    float per[{outputs}];
    float count = 0.0f;
    int32_t k;
    for (t = 0; t < 3; ++t) {{
        mean3[t] = 0.0f;
        sum3[t] = 0.0f;
    }}
    for (k = 1; k <= neighbours; ++k) {{
        int newest = window(readings + k * I2SL_HISTORY * I2SL_CHANNELS, x);
{_mlp_call("F2", d2, "x", "per")}
        if (newest) {{
            count += 1.0f;
            for (t = 0; t < 3; ++t) {{
                mean3[t] += per[t];
{"                sum3[t] += per[3 + t];" if outputs == 6 else ""}
            }}
        }}
    }}
    if (count < 1.0f) count = 1.0f;
    for (t = 0; t < 3; ++t) rey[t] = mean3[t] / count + sum3[t];"""
        decls = "    float mean3[3], sum3[3];\n"
        check_k = "neighbours < 1 || neighbours > I2SL_SLOTS - 1"
    else:
        body = f"""    int32_t k;
    int s;
    for (s = 0; s < I2SL_HISTORY; ++s) {{
        for (k = 1; k <= neighbours; ++k) {{
            float e[I2SL_ENC];
            encode(readings + (k * I2SL_HISTORY + s) * I2SL_CHANNELS, e);
            for (t = 0; t < I2SL_ENC; ++t) x[(s * (I2SL_SLOTS - 1) + (k - 1)) * I2SL_ENC + t] = e[t];
        }}
    }}
{_mlp_call("F2", d2, "x", "rey")}"""
        decls = ""
        check_k = "neighbours != I2SL_SLOTS - 1"
    source = f"""/* i2sl onboard controller (see i2sl_controller.h), generated by `i2sl export format=c`. */
#include <math.h>
#include <stdint.h>

#include "i2sl_controller.h"

#define I2SL_ENC {c}
#define I2SL_WIDTH {width}

static const float MEAN[I2SL_ENC] = {{
{mean}
}};
static const float STD[I2SL_ENC] = {{
{std}
}};
static const float LOST[{cleared}] = {{
{lost}
}};

{f1}
{f2}
static float activation(float v) {{
    return {ACTIVATIONS[net.activation_name]};
}}

/* y = x @ w + b (w row-major (n_in, n_out)), the activation on hidden layers. Each y[o] sums
 * b[o] + x[0] w[0][o] + x[1] w[1][o] + ... in that order; the rows are read contiguously. */
static void dense(const float *x, int n_in, const float *w, const float *b, int n_out, float *y, int hidden) {{
    int o, i;
    for (o = 0; o < n_out; ++o) y[o] = b[o];
    for (i = 0; i < n_in; ++i) {{
        const float xi = x[i];
        const float *row = w + i * n_out;
        for (o = 0; o < n_out; ++o) y[o] += xi * row[o];
    }}
    if (hidden) {{
        for (o = 0; o < n_out; ++o) y[o] = activation(y[o]);
    }}
}}

{_encode_fn(net)}

/* The encoded window of one slot, state-major (H, C); returns 1 if its newest reading arrived. */
static int window(const float *slot, float x[I2SL_HISTORY * I2SL_ENC]) {{
    int s, ok = 0;
    for (s = 0; s < I2SL_HISTORY; ++s) ok = encode(slot + s * I2SL_CHANNELS, x + s * I2SL_ENC);
    return ok;
}}

int i2sl_decide(const float *readings, int32_t neighbours, float command[3]) {{
    float x[{max(d_f2, d1[0][0])}];
{buffers}    float mig[3], rey[3], norm, scale;
{decls}    int t;
    command[0] = command[1] = command[2] = 0.0f;
    if ({check_k}) return -1;
    (void)window(readings, x);
{_mlp_call("F1", d1, "x", "mig")}
{body}
    for (t = 0; t < 3; ++t) {{
        float a = mig[t] + rey[t];
        command[t] = isfinite(a) ? a : 0.0f;
    }}
    norm = sqrtf(command[0] * command[0] + command[1] * command[1] + command[2] * command[2]);
    scale = I2SL_VMAX_MS / (norm > 1e-12f ? norm : 1e-12f);
    if (scale < 1.0f) {{
        for (t = 0; t < 3; ++t) command[t] *= scale;
    }}
    return 0;
}}

int32_t i2sl_decide_batch(const float *readings, int32_t batch, int32_t neighbours, float *commands) {{
    int32_t b, failed = 0;
    const int32_t per = (1 + neighbours) * I2SL_HISTORY * I2SL_CHANNELS;
    for (b = 0; b < batch; ++b) {{
        failed += i2sl_decide(readings + b * per, neighbours, commands + 3 * b) != 0;
    }}
    return failed;
}}
"""
    return header, source


def export_c(controller: str | Path, out_dir: str | Path, *, radio: str, slots: int | None = None) -> tuple[Path, Path]:
    """Write ``i2sl_controller.h`` and ``i2sl_controller.c`` of the controller file into ``out_dir``."""
    from i2sl.artefacts.controller_file import load_controller_file
    from i2sl.artefacts.onboard import OnboardNet

    arrays, meta = load_controller_file(controller)
    net = OnboardNet(arrays, meta, source=str(controller))
    header, source = c_sources(net, source_sha256=str(meta["sha256"]), radio=radio, slots=slots)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    h, c = out_dir / C_HEADER, out_dir / C_SOURCE
    write_text_atomic(h, header)
    write_text_atomic(c, source)
    return h, c


def build_shared(c_file: str | Path, out: str | Path, *, cc: str = "gcc") -> Path:
    """Compile the exported C into a shared library for the host (``controller=c``, the checks)."""
    if shutil.which(cc) is None:
        raise UserError(f"controller=c needs a C compiler ({cc} is not on PATH)")
    out = Path(out)
    error = compile_shared_library([cc, *CFLAGS], Path(c_file), out)
    if error is not None:
        raise UserError(f"{c_file}: {cc} failed: {error}")
    return out


class CFormat(ExportFormat):
    """``format=c``: C99 source and header, and their host build (``controller=c`` flies it)."""

    def export(self, request: ExportRequest) -> dict:
        """``models/iter<i>/c[_small]/``: ``i2sl_controller.h``, ``.c`` and ``libi2sl_controller.so``."""
        d = c_dir(request.models, request.iteration, small=request.small)
        header, source = export_c(request.controller, d, radio=request.radio)
        lib = build_shared(source, d / C_LIBRARY)  # the host build: controller=c flies it
        facts = net_facts(request.controller, source)
        return {"controller": facts.pop("controller"), "header": str(header), "library": str(lib), **facts}


C = CFormat()
