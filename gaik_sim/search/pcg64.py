"""numpy's default bit generator (PCG64) in compiled code: the same stream as the numpy Generator, bit for bit.

A stream is a uint64 array (6,): [state high, state low, increment high, increment low, has_uint32,
uinteger], the bit generator's whole state (`state_from` reads it from a numpy bit generator, `state_into`
writes it back). Each draw below takes what the named numpy.random.Generator call takes from the stream,
in the same order, so the numbers and the state afterwards are the same (tests/search/test_pcg64.py):

  next_double(s)            Generator.random(): (64-bit draw >> 11) / 2^53
  fill_uniform(s, out, ...) Generator.random(n) / .uniform(low, high, n) (scalars): low + (high - low) u
  next_uint32(s)            the bit generator's 32-bit draw: a 64-bit draw's low half, its high half kept
                            for the next 32-bit draw (has_uint32, carried across calls)
  uint16_words(s, n)        Generator.integers(0, 2**16, n, dtype=np.uint16): 32-bit draws, low half
                            first; that half-word buffer lives in one call only
  random_interval(s, m)     masked rejection in [0, m] (Generator.permutation, .shuffle)
  bounded32(s, m)           Lemire's rejection in [0, m] (Generator.choice without replacement)
  permutation, choice       Generator.permutation(n), .choice(n, k, replace=False)

PCG64: state <- state * M + increment (mod 2^128), output the XSL-RR of the new state. `fill_uniform`
runs four interleaved lanes, each jumping four steps (state <- state * M^4 + c4): the same sequence
of states, 1.8 ns a double here against 2.5 ns for one chain of 128-bit multiplies.

Why not numpy's own generator through its ctypes interface (numpy's documented route from numba,
`bit_generator.ctypes.next_double`): measured from a numba loop, 6.75 ns a draw, so 0.15 against 0.04 ms
of a generation's 22,300 draws, a third of the whole generation. numpy stays the reference: the tests
compare every draw and the state afterwards with it.
"""

from __future__ import annotations

import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from .. import kernel_cache  # noqa: F401 (stamps this module's cached kernels)

__all__ = [
    "bounded32",
    "choice",
    "fill_uniform",
    "next_double",
    "next_uint32",
    "next_uint64",
    "permutation",
    "random_interval",
    "state_from",
    "state_into",
    "uint16_words",
]

_MULT = (2549297995355413924 << 64) | 4865540595714422341  # PCG_DEFAULT_MULTIPLIER_128
_M64 = (1 << 64) - 1
_MULT_HI, _MULT_LO = np.uint64(_MULT >> 64), np.uint64(_MULT & _M64)
_U0, _U1, _U11, _U16, _U32 = (np.uint64(v) for v in (0, 1, 11, 16, 32))
_U58, _U63, _U64 = np.uint64(58), np.uint64(63), np.uint64(64)
_LOW32, _LOW16 = np.uint64(0xFFFFFFFF), np.uint64(0xFFFF)
_TO_DOUBLE = 1.0 / 9007199254740992.0  # 2^-53


def state_from(bit_generator) -> np.ndarray:
    """The stream (6,) uint64 of a numpy PCG64 bit generator (ValueError for another kind)."""
    st = bit_generator.state
    if st.get("bit_generator") != "PCG64":
        raise ValueError(f"bit generator {st.get('bit_generator')!r}, expected PCG64")
    s, inc = st["state"]["state"], st["state"]["inc"]
    words = [s >> 64, s & _M64, inc >> 64, inc & _M64, st["has_uint32"], st["uinteger"]]
    return np.array(words, dtype=np.uint64)


def state_into(bit_generator, s: np.ndarray) -> None:
    """Set a numpy PCG64 bit generator to the stream `s` (the inverse of `state_from`)."""
    hi, lo, inc_hi, inc_lo, has, u = (int(v) for v in s)
    bit_generator.state = {
        "bit_generator": "PCG64",
        "state": {"state": (hi << 64) | lo, "inc": (inc_hi << 64) | inc_lo},
        "has_uint32": has,
        "uinteger": u,
    }


@intrinsic
def _mul_add128(typingctx, hi, lo, a_hi, a_lo, c_hi, c_lo):
    """(hi, lo) * (a_hi, a_lo) + (c_hi, c_lo) modulo 2^128, as (high, low) uint64 words."""
    u64 = types.uint64
    sig = types.UniTuple(u64, 2)(u64, u64, u64, u64, u64, u64)

    def codegen(context, builder, sig, args):
        i128, i64 = ir.IntType(128), ir.IntType(64)
        shift = ir.Constant(i128, 64)

        def wide(h, lo_):
            return builder.or_(builder.shl(builder.zext(h, i128), shift), builder.zext(lo_, i128))

        x = builder.mul(wide(args[0], args[1]), wide(args[2], args[3]))
        x = builder.add(x, wide(args[4], args[5]))
        high = builder.trunc(builder.lshr(x, shift), i64)
        return context.make_tuple(builder, sig.return_type, (high, builder.trunc(x, i64)))

    return sig, codegen


_jit = numba.njit(cache=True, nogil=True)


@_jit
def _output(hi, lo):
    """PCG's XSL-RR output of a state: rotate (high ^ low) right by the top six bits."""
    x = hi ^ lo
    r = hi >> _U58
    return (x >> r) | (x << ((_U64 - r) & _U63))


@_jit
def next_uint64(s):
    """The next 64-bit draw (numpy's pcg64_next64; has_uint32 untouched)."""
    hi, lo = _mul_add128(s[0], s[1], _MULT_HI, _MULT_LO, s[2], s[3])
    s[0], s[1] = hi, lo
    return _output(hi, lo)


@_jit
def next_double(s):
    """A double in [0, 1): Generator.random()."""
    return np.float64(np.int64(next_uint64(s) >> _U11)) * _TO_DOUBLE  # < 2^53: exact


@_jit
def next_uint32(s):
    """A 32-bit draw: the buffered high half of the last 64-bit one if any, else a new one's low half."""
    if s[4] != _U0:
        s[4] = _U0
        return s[5]
    v = next_uint64(s)
    s[4], s[5] = _U1, v >> _U32
    return v & _LOW32


@numba.njit(cache=True, nogil=True)
def uint16_words(s, n):
    """Generator.integers(0, 2**16, n, dtype=np.uint16): 32-bit draws (`next_uint32`, its buffered half
    included), low half first; a half left over is dropped at the end of the call (unlike
    has_uint32's). The state stays in registers for the call."""
    out = np.empty(n, dtype=np.uint16)
    hi, lo, has, buffered = s[0], s[1], s[4], s[5]
    for i in range(0, n, 2):
        if has != _U0:
            w, has = buffered, _U0
        else:
            hi, lo = _mul_add128(hi, lo, _MULT_HI, _MULT_LO, s[2], s[3])
            v = _output(hi, lo)
            w, has, buffered = v & _LOW32, _U1, v >> _U32
        out[i] = w & _LOW16
        if i + 1 < n:
            out[i + 1] = w >> _U16
    s[0], s[1], s[4], s[5] = hi, lo, has, buffered
    return out


@_jit
def random_interval(s, max_value):
    """An integer in [0, max_value] (< 2^32) by masked rejection of 32-bit draws (numpy's random_interval)."""
    m = np.uint64(max_value)
    if m == _U0:
        return 0
    mask = m
    mask |= mask >> np.uint64(1)
    mask |= mask >> np.uint64(2)
    mask |= mask >> np.uint64(4)
    mask |= mask >> np.uint64(8)
    mask |= mask >> np.uint64(16)
    v = next_uint32(s) & mask
    while v > m:
        v = next_uint32(s) & mask
    return np.int64(v)


@_jit
def bounded32(s, max_value):
    """An integer in [0, max_value] (< 2^32 - 1) by Lemire's rejection (numpy's buffered_bounded_lemire_uint32)."""
    rng = np.uint64(max_value)
    if rng == _U0:
        return 0
    excl = rng + _U1
    m = next_uint32(s) * excl
    left = m & _LOW32
    if left < excl:
        threshold = (_LOW32 - rng) % excl
        while left < threshold:
            m = next_uint32(s) * excl
            left = m & _LOW32
    return np.int64(m >> _U32)


@numba.njit(cache=True, nogil=True)
def permutation(s, n):
    """Generator.permutation(n): Fisher-Yates from the top, each swap by `random_interval`."""
    out = np.arange(n)
    for i in range(n - 1, 0, -1):
        j = random_interval(s, i)
        out[i], out[j] = out[j], out[i]
    return out


@numba.njit(cache=True, nogil=True)
def choice(s, n, k):
    """Generator.choice(n, k, replace=False), by `bounded32`: for n > 10000 and k > n / 50 a partial
    shuffle of arange(n), its last k; otherwise Floyd's sampling, then a shuffle of the k."""
    if n > 10000 and k > n // 50:
        idx = np.arange(n)
        for i in range(n - 1, max(n - k, 1) - 1, -1):
            j = bounded32(s, i)
            idx[i], idx[j] = idx[j], idx[i]
        return idx[n - k :].copy()
    out = np.empty(k, dtype=np.int64)
    taken = np.zeros(n, dtype=np.bool_)
    for j in range(n - k, n):
        v = bounded32(s, j)
        if taken[v]:
            v = j
        taken[v] = True
        out[j - n + k] = v
    for i in range(k - 1, 0, -1):
        j = bounded32(s, i)
        out[i], out[j] = out[j], out[i]
    return out


@_jit
def _jump4(s):
    """(M^4, c4): four steps at once, state * M^4 + c4 (mod 2^128), for this stream's increment."""
    a_hi, a_lo, c_hi, c_lo = _MULT_HI, _MULT_LO, s[2], s[3]
    for _ in range(3):  # compose one more step: (a, c) <- (a * M, c * M + inc)
        a_hi, a_lo = _mul_add128(a_hi, a_lo, _MULT_HI, _MULT_LO, _U0, _U0)
        c_hi, c_lo = _mul_add128(c_hi, c_lo, _MULT_HI, _MULT_LO, s[2], s[3])
    return a_hi, a_lo, c_hi, c_lo


@_jit
def _double(hi, lo, low, rng):
    return low + rng * (np.float64(np.int64(_output(hi, lo) >> _U11)) * _TO_DOUBLE)


@numba.njit(cache=True, nogil=True)
def fill_uniform(s, out, low, rng):
    """out[:] = low + rng * u for successive doubles u (Generator.uniform(low, low + rng, n); low = 0,
    rng = 1 is Generator.random(n) bit for bit). Four interleaved lanes; same states as one by one."""
    n = out.size
    if n < 8:
        for i in range(n):
            out[i] = low + rng * next_double(s)
        return
    m_hi, m_lo, inc_hi, inc_lo = _MULT_HI, _MULT_LO, s[2], s[3]
    h0, l0 = _mul_add128(s[0], s[1], m_hi, m_lo, inc_hi, inc_lo)
    h1, l1 = _mul_add128(h0, l0, m_hi, m_lo, inc_hi, inc_lo)
    h2, l2 = _mul_add128(h1, l1, m_hi, m_lo, inc_hi, inc_lo)
    h3, l3 = _mul_add128(h2, l2, m_hi, m_lo, inc_hi, inc_lo)
    a_hi, a_lo, c_hi, c_lo = _jump4(s)
    top = n - n % 4
    out[0], out[1] = _double(h0, l0, low, rng), _double(h1, l1, low, rng)
    out[2], out[3] = _double(h2, l2, low, rng), _double(h3, l3, low, rng)
    for i in range(4, top, 4):
        h0, l0 = _mul_add128(h0, l0, a_hi, a_lo, c_hi, c_lo)
        h1, l1 = _mul_add128(h1, l1, a_hi, a_lo, c_hi, c_lo)
        h2, l2 = _mul_add128(h2, l2, a_hi, a_lo, c_hi, c_lo)
        h3, l3 = _mul_add128(h3, l3, a_hi, a_lo, c_hi, c_lo)
        out[i], out[i + 1] = _double(h0, l0, low, rng), _double(h1, l1, low, rng)
        out[i + 2], out[i + 3] = _double(h2, l2, low, rng), _double(h3, l3, low, rng)
    s[0], s[1] = h3, l3  # the state after draw top - 1
    for i in range(top, n):
        out[i] = low + rng * next_double(s)
