"""How a user's name is typeset: one symbol per name, the same in the PDF, the Markdown, the figures and the
notebook. Pure string functions (no SymPy): the figure process uses them too.

The rules, as engineers write symbols:

- a Greek letter's name is the letter: ``eta`` -> η, ``Omega_2`` -> Ω₂;
- a letter and digits is a letter with a numeric subscript: ``m1`` -> m₁, ``b12`` -> b₁₂, ``c0`` -> c₀;
- a letter (or Greek letter), an underscore and a label is a letter with an upright subscript:
  ``k_rubber`` -> k_rubber, ``m_f`` -> m_f, ``k_front_left`` -> k_front,left, ``b_12`` -> b₁₂;
- any other word is one upright symbol, never a product of letters: ``tyre`` -> \\mathrm{tyre};
  a mass named by a word gets the mass letter, ``engine`` -> m_engine (its coordinate x_engine,
  its velocity v_engine); a massless node ``fluid`` is its coordinate x_fluid;
- a name with any other character (spaces, punctuation, letters beyond ASCII) is not maths: it is shown as
  escaped text (:func:`tex_name` returns None and the caller escapes it).

>>> tex_name("m1"), tex_name("k_rubber"), tex_name("engine"), tex_name("omega_2"), tex_name("eta_road")
('m_{1}', 'k_{\\\\mathrm{rubber}}', '\\\\mathrm{engine}', '\\\\omega_{2}', '\\\\eta_{\\\\mathrm{road}}')
>>> mass_tex("engine"), mass_tex("m2"), coordinate_sub("engine", 1), coordinate_sub("m2", 2), coordinate_sub("m_f", 1)
('m_{\\\\mathrm{engine}}', 'm_{2}', '\\\\mathrm{engine}', '2', '\\\\mathrm{f}')
>>> print(tex_name("a b"))
None
"""
from __future__ import annotations

import re

__all__ = ["GREEK", "tex_name", "mass_tex", "coordinate_sub", "is_word", "split"]

GREEK = frozenset({
    "alpha", "beta", "gamma", "delta", "epsilon", "zeta", "eta", "theta", "iota", "kappa", "lambda", "mu", "nu",
    "xi", "pi", "rho", "sigma", "tau", "upsilon", "phi", "chi", "psi", "omega", "Gamma", "Delta", "Theta",
    "Lambda", "Xi", "Pi", "Sigma", "Phi", "Psi", "Omega",
})

_HEAD_DIGITS = re.compile(r"^([A-Za-z]+)(\d+)$")  # m1, b12, omega2
_HEAD_LABEL = re.compile(r"^([A-Za-z]+)_([A-Za-z0-9]+(?:_[A-Za-z0-9]+)*)$")  # k_rubber, omega_2, k_front_left
_WORD = re.compile(r"^[A-Za-z][A-Za-z0-9]*$")


def _head(letters: str) -> str | None:
    """A symbol's letter: one Latin letter, or a Greek letter's name; None for a longer word."""
    if letters in GREEK:
        return "\\" + letters
    if len(letters) == 1:
        return letters
    return None


def split(name: str) -> tuple[str, str] | None:
    """``(head, subscript)`` of a letter-with-subscript name in LaTeX, ``subscript`` empty for a bare letter;
    None for a word or a name that is not maths.

    >>> split("k_rubber"), split("m1"), split("eta"), split("engine")
    (('k', '\\\\mathrm{rubber}'), ('m', '1'), ('\\\\eta', ''), None)
    """
    head = _head(name)
    if head is not None:
        return head, ""
    m = _HEAD_DIGITS.match(name)
    if m and _head(m.group(1)) is not None:
        return _head(m.group(1)), m.group(2)
    m = _HEAD_LABEL.match(name)
    if m and _head(m.group(1)) is not None:
        label = m.group(2)
        if label.isdigit():
            return _head(m.group(1)), label
        if label in GREEK:  # k_mu -> k_mu with the Greek letter
            return _head(m.group(1)), "\\" + label
        return _head(m.group(1)), r"\mathrm{" + label.replace("_", ",") + "}"
    return None


def is_word(name: str) -> bool:
    """A name of letters and digits that is not a letter with a subscript (``engine``, ``tyre``, ``kr2``)."""
    return bool(_WORD.match(name)) and split(name) is None


def tex_name(name: str) -> str | None:
    """The LaTeX symbol of a name, or None when it is not maths (the caller shows it as escaped text)."""
    s = split(name)
    if s is not None:
        head, sub = s
        return head + (f"_{{{sub}}}" if sub else "")
    if is_word(name):
        return r"\mathrm{" + name + "}"
    m = _HEAD_LABEL.match(name)  # a word with a label: kr_front -> \mathrm{kr}_{\mathrm{front}}
    if m:
        label = m.group(2)
        sub = label if label.isdigit() else r"\mathrm{" + label.replace("_", ",") + "}"
        return r"\mathrm{" + m.group(1) + "}" + f"_{{{sub}}}"
    return None


def mass_tex(name: str) -> str | None:
    """A mass's symbol: its own when it is a letter with a subscript, else the mass letter with the word as an
    upright subscript (``engine`` -> m_engine); None when the name is not maths."""
    if is_word(name):
        return r"m_{\mathrm{" + name + "}}"
    return tex_name(name)


def coordinate_sub(name: str, index: int | None) -> str | None:
    """The subscript of a coordinate (x and v): for a mass (``index`` its place, from 1) the index for the
    paper's ``m1`` style, the label of ``m_engine``, the word of ``engine``; for a massless node (``index``
    None) the node's own symbol (``fluid`` -> x_fluid, ``n1`` -> x_n1). None when the name is not maths."""
    if index is None:
        return tex_name(name)
    s = split(name)
    if s is not None:
        head, sub = s
        if re.fullmatch(r"[A-Za-z]\d+", name):  # m1, m2: x1, x2 follow the order of the masses
            return str(index)
        if sub:
            return sub
        return head  # a bare letter or Greek letter: x_M, x_mu
    if is_word(name):
        return r"\mathrm{" + name + "}"
    t = tex_name(name)
    return None if t is None else "{" + t + "}"
