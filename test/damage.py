"""Damaged copies of a file for the reader tests: truncated, or with bytes overwritten
(single bytes anywhere, or an 8-byte run), the kind by turns, from a seeded RNG."""

import random


def damaged_copies(data, seed, count):
    """Yield `count` damaged copies (bytearray) of `data`, the same for the same seed."""
    rng = random.Random(seed)
    for i in range(count):
        b = bytearray(data)
        kind = i % 3
        if kind == 0:
            b = b[:rng.randrange(len(b))]
        elif kind == 1:
            for _ in range(rng.choice([1, 4, 32])):
                b[rng.randrange(len(b))] = rng.randrange(256)
        else:
            p = rng.randrange(len(b) - 8)
            b[p:p + 8] = bytes(rng.randrange(256) for _ in range(8))
        yield b
