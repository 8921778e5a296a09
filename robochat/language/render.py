"""Render an AST back to canonical tokens: ``parse(render(ast)) == ast``.

Canonical tokens are the card words: upper case, one digit per token, POINT for the decimal
point, each program closed by EXECUTE.
"""

from __future__ import annotations

from decimal import Decimal

from robochat.language.nodes import Action, MacroDef, Program, Repeat, Reset, RunMacro, Script, SetParam, Stmt

__all__ = ["number_tokens", "render", "render_pretty", "render_text"]


def number_tokens(value: float | int) -> tuple[str, ...]:
    """``90`` -> ``('9', '0')``; ``2.5`` -> ``('2', 'POINT', '5')``. Shortest round-trip digits."""
    if isinstance(value, float) and value.is_integer():
        value = int(value)
    text = format(Decimal(repr(value)), "f") if isinstance(value, float) else str(int(value))
    return tuple("POINT" if ch == "." else ch for ch in text)


def _stmt(s: Stmt) -> tuple[str, ...]:
    if isinstance(s, SetParam):
        return number_tokens(s.value) + (s.param,)
    if isinstance(s, Action):
        return (s.name,)
    if isinstance(s, Reset):
        return ("RESET",)
    if isinstance(s, Repeat | MacroDef):
        keyword = "REPEAT" if isinstance(s, Repeat) else "MACRO"
        head = number_tokens(s.count if isinstance(s, Repeat) else s.number) + (keyword,)
        return head + tuple(w for b in s.body for w in _stmt(b)) + ("END",)
    if isinstance(s, RunMacro):
        return number_tokens(s.number) + ("RUN",)
    raise TypeError(f"not a RoboChat statement: {s!r}")


def render(node: Script | Program | Stmt) -> tuple[str, ...]:
    """Canonical tokens of a script, a program (with its EXECUTE) or a statement."""
    if isinstance(node, Script):
        return tuple(w for p in node.programs for w in render(p))
    if isinstance(node, Program):
        return tuple(w for s in node.body for w in _stmt(s)) + ("EXECUTE",)
    return _stmt(node)


def render_text(node: Script | Program | Stmt) -> str:
    """Canonical tokens joined by single spaces (the form of the paper's Fig. 1)."""
    return " ".join(render(node))


def _pretty(body: tuple[Stmt, ...], depth: int) -> list[str]:
    pad = "  " * depth
    out: list[str] = []
    for s in body:
        if isinstance(s, Repeat | MacroDef):
            out.append(pad + " ".join(_head(s)))
            out.extend(_pretty(s.body, depth + 1))
            out.append(pad + "END")
        else:
            out.append(pad + " ".join(_stmt(s)))
    return out


def _head(s: Repeat | MacroDef) -> tuple[str, ...]:
    if isinstance(s, Repeat):
        return number_tokens(s.count) + ("REPEAT",)
    return number_tokens(s.number) + ("MACRO",)


def render_pretty(node: Script | Program) -> str:
    """One statement per line, blocks indented; parses to the same AST."""
    programs = node.programs if isinstance(node, Script) else (node,)
    lines: list[str] = []
    for p in programs:
        lines.extend(_pretty(p.body, 0))
        lines.append("EXECUTE")
    return "\n".join(lines) + "\n"
