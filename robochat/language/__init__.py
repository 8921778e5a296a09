"""The RoboChat language: grammar, AST, errors, checks and the live composer.

May import: :mod:`robochat.errors` and the shared root modules only; nothing else of robochat.
"""

from robochat.language.checker import check_program, check_script
from robochat.language.composer import Composer, Feedback, MacroSource, MacroTable
from robochat.language.format import format_source
from robochat.language.lexer import Tok, tokenize, tokenize_words
from robochat.language.nodes import (
    Action,
    MacroDef,
    Pos,
    Program,
    Repeat,
    Reset,
    RunMacro,
    Script,
    SetParam,
    Stmt,
)
from robochat.language.parser import parse, parse_program, parse_tokens
from robochat.language.profile import Profile, default_profile, load_profile
from robochat.language.render import render, render_pretty, render_text

__all__ = [
    "Action",
    "Composer",
    "Feedback",
    "MacroSource",
    "MacroTable",
    "MacroDef",
    "Pos",
    "Profile",
    "Program",
    "Repeat",
    "Reset",
    "RunMacro",
    "Script",
    "SetParam",
    "Stmt",
    "Tok",
    "check_program",
    "check_script",
    "default_profile",
    "format_source",
    "load_profile",
    "parse",
    "parse_program",
    "parse_tokens",
    "render",
    "render_pretty",
    "render_text",
    "tokenize",
    "tokenize_words",
]
