"""Bit streams: a vectorised writer and a bounds-checked reader (LSB first).

The byte format of :func:`~animlib.compress.compress` (:mod:`animlib.compress.container`)
packs its fields into one bit stream: fields of a given width, Elias-gamma coded integers
(small values cheap) and Golomb-Rice coded residuals (:func:`~animlib.compress.rice_encode`:
a unary stream of quotients, then the low bits). Bits are numbered from the least significant
bit of the first byte on (``numpy.packbits(..., bitorder="little")``).

The reader never reads past its end: every read checks the bits left first and raises a
:class:`ValueError` that names the field being read, so a truncated or damaged stream is
reported, not decoded into garbage or a crash.
"""
from __future__ import annotations

import numpy as np

__all__ = ["BitWriter", "BitReader"]


class BitWriter:
    """Collects fields, then packs them all at once (:meth:`to_bytes`).

    Each :meth:`write` appends ``n`` fields of given widths; nothing is packed until
    :meth:`to_bytes`, which expands every field into its bits in one vectorised pass.
    """

    def __init__(self):
        self._values: list[np.ndarray] = []
        self._widths: list[np.ndarray] = []
        self.nbits = 0

    def write(self, values, widths) -> None:
        """Append unsigned integer fields.

        Parameters
        ----------
        values : array_like of int, shape (n,)
            Non-negative values, each below ``2 ** width``.
        widths : int or array_like of int, shape (n,)
            Bits per field, 0..64.

        Returns
        -------
        None

        Raises
        ------
        ValueError
            On a width outside 0..64 or a value that does not fit its width.
        """
        v = np.asarray(values, np.uint64).ravel()
        w = np.broadcast_to(np.asarray(widths, np.int64), v.shape).copy()
        if w.size and (w.min() < 0 or w.max() > 64):
            raise ValueError("widths: expected 0..64 bits per field")
        too_big = (w < 64) & (v >> np.minimum(w, 63).astype(np.uint64) > 0)
        if too_big.any():
            i = int(np.flatnonzero(too_big)[0])
            raise ValueError(f"values: {int(v[i])} does not fit in {int(w[i])} bits")
        self._values.append(v)
        self._widths.append(w)
        self.nbits += int(w.sum())

    def write_bits(self, bits) -> None:
        """Append raw bits (booleans), e.g. a Rice code's unary and low-bit streams.

        Parameters
        ----------
        bits : array_like of bool, shape (n,)

        Returns
        -------
        None
        """
        b = np.asarray(bits, bool).ravel()
        self.write(b.astype(np.uint64), 1)

    def write_gamma(self, z) -> None:
        """Append non-negative integers as Elias gamma codes of ``z + 1``.

        ``N = floor(log2(z + 1))`` ones, a zero, then the ``N`` low bits of ``z + 1``:
        ``2 N + 1`` bits (:func:`~animlib.compress.entropy._gamma_bits`).

        Parameters
        ----------
        z : array_like of int, shape (n,)
            Non-negative integers.

        Returns
        -------
        None
        """
        z = np.asarray(z, np.int64).ravel()
        if z.size and z.min() < 0:
            raise ValueError("z: expected non-negative integers")
        v = (z + 1).astype(np.uint64)
        n = np.floor(np.log2(v.astype(float))).astype(np.int64)
        n = np.where(v >> n.astype(np.uint64) == 0, n - 1, n)          # float rounding guard
        n = np.where(v >> (n + 1).astype(np.uint64) > 0, n + 1, n)
        ones = (np.uint64(1) << n.astype(np.uint64)) - np.uint64(1)
        low = v - (np.uint64(1) << n.astype(np.uint64))
        vals = np.stack([ones, np.zeros_like(v), low], axis=1).ravel()
        wid = np.stack([n, np.ones_like(n), n], axis=1).ravel()
        self.write(vals, wid)

    def write_sized(self, z) -> None:
        """Append non-negative integers each as a 6-bit length ``n`` and its ``n`` bits
        (``n = 0`` for zero): ``6 + bit_length(z)`` bits, for values that may be large.

        Parameters
        ----------
        z : array_like of int, shape (n,)
            Integers in ``0 .. 2**62 − 1``.

        Returns
        -------
        None
        """
        z = np.asarray(z, np.int64).ravel()
        if z.size and (z.min() < 0 or z.max() >= 1 << 62):
            raise ValueError("z: expected integers in 0 .. 2**62 - 1")
        n = np.array([int(x).bit_length() for x in z], np.int64)
        self.write(np.stack([n, z], 1).ravel(), np.stack([np.full_like(n, 6), n], 1).ravel())

    def to_bytes(self) -> bytes:
        """The packed stream, padded with zero bits to whole bytes.

        Returns
        -------
        bytes
            ``ceil(nbits / 8)`` bytes.
        """
        if not self._values:
            return b""
        v = np.concatenate(self._values)
        w = np.concatenate(self._widths)
        keep = w > 0
        v, w = v[keep], w[keep]
        total = int(w.sum())
        start = np.concatenate([[0], np.cumsum(w)[:-1]])
        owner = np.repeat(np.arange(len(w)), w)
        pos = (np.arange(total) - start[owner]).astype(np.uint64)
        bits = ((v[owner] >> pos) & np.uint64(1)).astype(np.uint8)
        return np.packbits(bits, bitorder="little").tobytes()


class BitReader:
    """Reads the fields of a :class:`BitWriter` stream, checking every length first.

    Parameters
    ----------
    data : bytes-like
        The packed stream.
    """

    def __init__(self, data):
        self.bits = np.unpackbits(np.frombuffer(bytes(data), np.uint8), bitorder="little")
        self.n = len(self.bits)
        self.pos = 0
        self._zeros = None

    def left(self) -> int:
        """Bits not read yet.

        Returns
        -------
        int
        """
        return self.n - self.pos

    def _need(self, nbits: int, what: str) -> None:
        if nbits < 0 or self.pos + nbits > self.n:
            raise ValueError(f"data: truncated or corrupt while reading {what} (needs {nbits} "
                             f"bits at bit {self.pos}, {self.left()} left)")

    def read(self, n: int, width: int, what: str) -> np.ndarray:
        """``n`` unsigned fields of ``width`` bits.

        Parameters
        ----------
        n, width : int
            Number of fields and bits per field (0..64).
        what : str
            What is being read (for the error message).

        Returns
        -------
        ndarray of uint64, shape (n,)

        Raises
        ------
        ValueError
            If the stream has fewer bits left than the fields need.
        """
        n, width = int(n), int(width)
        if n < 0 or not 0 <= width <= 64:
            raise ValueError(f"data: corrupt field size while reading {what}")
        self._need(n * width, what)
        if width == 0:
            return np.zeros(n, np.uint64)
        b = self.bits[self.pos:self.pos + n * width].reshape(n, width).astype(np.uint64)
        self.pos += n * width
        return (b << np.arange(width, dtype=np.uint64)).sum(axis=1, dtype=np.uint64)

    def read_var(self, widths, what: str) -> np.ndarray:
        """Fields of varying widths.

        Parameters
        ----------
        widths : array_like of int, shape (n,)
            Bits per field (each 0..64).
        what : str
            What is being read (for the error message).

        Returns
        -------
        ndarray of uint64, shape (n,)
        """
        w = np.asarray(widths, np.int64).ravel()
        if w.size and (w.min() < 0 or w.max() > 64):
            raise ValueError(f"data: corrupt field size while reading {what}")
        total = int(w.sum())
        self._need(total, what)
        start = np.concatenate([[0], np.cumsum(w)[:-1]])
        owner = np.repeat(np.arange(len(w)), w)
        b = self.bits[self.pos:self.pos + total].astype(np.uint64)
        sh = (np.arange(total) - start[owner]).astype(np.uint64)
        out = np.zeros(len(w), np.uint64)
        np.add.at(out, owner, b << sh)
        self.pos += total
        return out

    def _next_zeros(self, n: int, what: str) -> np.ndarray:
        """Positions of the next ``n`` zero bits from the cursor (n,)."""
        if self._zeros is None:
            self._zeros = np.flatnonzero(self.bits == 0)
        i = int(np.searchsorted(self._zeros, self.pos))
        z = self._zeros[i:i + n]
        if len(z) < n:
            raise ValueError(f"data: truncated or corrupt while reading {what} (a unary code "
                             f"runs past the end at bit {self.pos})")
        return z

    def read_gamma(self, n: int, what: str, limit: int = 62) -> np.ndarray:
        """``n`` Elias gamma codes (:meth:`BitWriter.write_gamma`).

        Parameters
        ----------
        n : int
            Number of codes.
        what : str
            What is being read (for the error message).
        limit : int
            Longest allowed prefix (a longer one is a corrupt stream).

        Returns
        -------
        ndarray of int64, shape (n,)
            The values ``z``.
        """
        out = np.empty(int(n), np.int64)
        for i in range(int(n)):          # gamma codes are headers: a few per segment
            z = int(self._next_zeros(1, what)[0])
            k = z - self.pos
            if k > limit:
                raise ValueError(f"data: corrupt gamma code while reading {what} ({k} bits)")
            self.pos = z + 1
            low = int(self.read(1, k, what)[0]) if k else 0
            out[i] = (1 << k) + low - 1
        return out

    def read_sized(self, n: int, what: str) -> np.ndarray:
        """``n`` integers of :meth:`BitWriter.write_sized`.

        Parameters
        ----------
        n : int
            Number of integers.
        what : str
            What is being read (for the error message).

        Returns
        -------
        ndarray of int64, shape (n,)
        """
        out = np.empty(int(n), np.int64)
        for i in range(int(n)):
            k = int(self.read(1, 6, what)[0])
            if k > 62:
                raise ValueError(f"data: corrupt integer length {k} while reading {what}")
            out[i] = int(self.read(1, k, what)[0]) if k else 0
        return out

    def read_rice(self, n: int, k: int, what: str) -> np.ndarray:
        """``n`` Golomb-Rice codes with parameter ``k``: the unary quotients, then the low
        bits (:func:`~animlib.compress.rice_encode`).

        Parameters
        ----------
        n, k : int
            Number of codes and the Rice parameter.
        what : str
            What is being read (for the error message).

        Returns
        -------
        ndarray of int64, shape (n,)
            The non-negative values.
        """
        n = int(n)
        if n == 0:
            return np.zeros(0, np.int64)
        zeros = self._next_zeros(n, what)
        q = np.diff(np.concatenate([[self.pos - 1], zeros])) - 1
        if q.max() > (1 << 40):
            raise ValueError(f"data: corrupt Rice code while reading {what}")
        self.pos = int(zeros[-1]) + 1
        low = self.read(n, k, what).astype(np.int64)
        return (q.astype(np.int64) << k) | low
