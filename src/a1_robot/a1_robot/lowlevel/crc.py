"""The A1 frame checksum: CRC-32 (poly 0x04C11DB7) over little-endian u32 words, MSB first.

The SDK's loop (``A1_LOWLEVEL.md``) shifts each 32-bit word into the register from bit 31 down to
bit 0, starting at 0xFFFFFFFF, with no reflection and no final XOR. Feeding a data bit after the
shift instead of before it changes nothing (the bit shifted out is the same), so this is the
textbook MSB-first CRC-32 ("CRC-32/MPEG-2") of the byte string in which every word is written
big-endian.

:func:`a1_crc32` computes it with the C table implementation in :mod:`zlib`, which runs the same
polynomial bit-reflected: reflecting the input bits (byte swap + bit reversal of each byte) and
the resulting register turns one into the other. :func:`a1_crc32_reference` is the SDK's loop,
bit by bit, kept as the executable specification the fast one is tested against.
"""

from __future__ import annotations

import zlib
from collections.abc import Iterable

import numpy as np

CRC_POLYNOMIAL = 0x04C11DB7
CRC_INITIAL = 0xFFFFFFFF
_MASK32 = 0xFFFFFFFF

_BIT_REVERSED_BYTES = bytes(int(f"{b:08b}"[::-1], 2) for b in range(256))
"""Translation table: byte -> the same byte with its 8 bits in reverse order."""


def a1_crc32_reference(words: Iterable[int]) -> int:
    """Return the A1 CRC of ``words`` (u32 values), bit by bit exactly as the SDK loop does it.

    Slow (about 1 ms per frame); for tests and documentation. Use :func:`a1_crc32` on frames.
    """
    crc = CRC_INITIAL
    for word in words:
        for bit in range(31, -1, -1):
            top = crc & 0x80000000
            crc = (crc << 1) & _MASK32
            if top:
                crc ^= CRC_POLYNOMIAL
            if (word >> bit) & 1:
                crc ^= CRC_POLYNOMIAL
    return crc


def a1_crc32(data: bytes | bytearray | memoryview) -> int:
    """Return the A1 CRC of ``data`` read as little-endian u32 words.

    Args:
        data: the covered bytes, e.g. ``frame[:4 * LOWCMD_CRC_WORDS]``; length a multiple of 4.

    Raises:
        ValueError: if ``len(data)`` is not a multiple of 4.
    """
    n = len(data)
    if n % 4:
        raise ValueError(f"CRC input must be whole u32 words, got {n} bytes")
    big_endian_words = np.frombuffer(data, dtype="<u4").byteswap().tobytes()
    # zlib's crc32 is the reflected algorithm with init and final XOR 0xFFFFFFFF; undo the final
    # XOR, then reflect the 32-bit register back (reverse the bytes, reverse each byte's bits).
    reflected = zlib.crc32(big_endian_words.translate(_BIT_REVERSED_BYTES)) ^ _MASK32
    return int.from_bytes(reflected.to_bytes(4, "little").translate(_BIT_REVERSED_BYTES), "big")
