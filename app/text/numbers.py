"""How a number reads on the page: a power of ten as one (1.52·10⁵, 4.3·10⁻⁵), never as Python
writes it (1.52e+05), in the lessons' texts, the metrics table and the menus of found points."""

from __future__ import annotations

SUPERSCRIPTS = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def power(exponent: int) -> str:
    """10⁵ for 5, 10⁻⁶ for -6."""
    return "10" + str(exponent).translate(SUPERSCRIPTS)


def readable(value: float, spec: str = ".3g") -> str:
    """`format(value, spec)` with its exponent, if any, as a power of ten: 1.52·10⁵ for 1.52e+05,
    4.3·10⁻⁵ for 4.3e-05; 0.00043 and 152 as they are."""
    text = format(value, spec)
    mantissa, e, exponent = text.lower().partition("e")
    if not e or not exponent.lstrip("+-").isdigit():
        return text  # (no exponent, or inf and nan)
    return f"{mantissa}·{power(int(exponent))}"
