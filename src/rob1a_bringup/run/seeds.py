"""Seeds, one rule for every command: a seed is an integer in [0, MAX_SEED], a seed range
``1,2,5-9`` lists seeds and ranges (both ends included).

The sim's ``seed`` parameter is an int32, so MAX_SEED is its largest value. ``rob1a run``,
``rob1a track``, ``rob1a grade``, ``rob1a compare``, ``rob1a map`` and ``rob1a.run(...)``
check their seeds here, with the same messages.
"""

from __future__ import annotations

from rob1a_interfaces.errors import Rob1aError

__all__ = ["MAX_SEED", "SeedError", "check_seed", "parse_seed_range"]

MAX_SEED = 2**31 - 1
"""The largest seed a run, a track, a grade or a comparison accepts (the sim's seed parameter is an int32)."""


class SeedError(Rob1aError):
    """A seed or a seed range that is not one."""


def check_seed(value: object, option: str = "--seed") -> int:
    """``value`` as a seed: an integer in [0, MAX_SEED] (not a bool); SeedError otherwise."""
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= MAX_SEED:
        raise SeedError(f"{option} must be an integer in [0, {MAX_SEED}], got {value}")
    return value


def parse_seed_range(text: str, option: str = "--seeds") -> list[int]:
    """``"0,1,5-9"`` -> [0, 1, 5, 6, 7, 8, 9], in the order given; SeedError naming
    ``option`` for an item that is neither a seed nor a rising range, a seed out of
    [0, MAX_SEED], or no seed at all."""
    seeds: list[int] = []
    for part in str(text).split(","):
        part = part.strip()
        if not part:
            continue
        try:
            if "-" in part:
                low, high = (int(p) for p in part.split("-", 1))
                if high < low:
                    raise ValueError
                seeds.extend(range(low, high + 1))
            else:
                seeds.append(int(part))
        except ValueError:
            raise SeedError(f"{option} must look like 1,2,5-9, got {text!r}") from None
    if not seeds or any(not 0 <= s <= MAX_SEED for s in seeds):
        raise SeedError(f"{option} must be whole numbers in [0, {MAX_SEED}], got {text!r}")
    return seeds
