"""Pass 1: source text -> typed AST, with syntax errors located and explained.

The grammar is `grammar/flsys.lark`, installed as package data `facelsys.grammar`, parsed with
Lark's LALR parser in strict mode (no conflicts allowed) with positions on every node. On a
syntax error the parser skips ahead and goes on, so several errors are reported at once.

Depth. Lark's LALR parser keeps its stack in a list and the AST is built without recursion
(`Transformer_NonRecursive`), so any nesting parses; a chain of one precedence level
(`a + b + c`, `x or y or z`) becomes one `ast.Chain` node, however long. Then the nesting is
measured (iteratively) against `facelsys.base.limits.MAX_EXPRESSION_DEPTH` and
`MAX_OPERATOR_DEPTH`, and deeper nesting is a located `FlsysDepthError`: every later pass
(checker, lowering, printer, evaluation, prediction, JSON) recurses once per level, and may,
since no tree it is given is deeper than that.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import os
import re
import stat
import sys
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Any

import lark
from lark import Lark, Token, Tree, v_args
from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedInput, UnexpectedToken
from lark.lexer import PatternStr
from lark.visitors import Transformer_NonRecursive

from facelsys.base.atomic import atomic_write
from facelsys.base.errors import FacelsysError
from facelsys.base.files import open_input, read_limited
from facelsys.base.limits import MAX_EXPRESSION_DEPTH, MAX_OPERATOR_DEPTH
from facelsys.compiler import ast
from facelsys.compiler.diagnostics import (
    CompileError,
    FlsysDepthError,
    FlsysError,
    FlsysSyntaxError,
    FlsysWarning,
    Span,
    did_you_mean,
)

MAX_SYNTAX_ERRORS = 10

# How expected terminals read in an error message.
_TERMINAL_WORDS = {
    "NAME": "a name",
    "NUMBER": "a number",
    "STRING": 'a "quoted string"',
    "COLOR": "a colour #rrggbb",
    "COMPARE": "a comparison",
    "ADD": "'+' or '-'",
    "MUL": "'*' or '/'",
}


@cache
def grammar_text() -> str:
    """The grammar, read from the installed package (works from a wheel, not only a checkout)."""
    return resources.files("facelsys.grammar").joinpath("flsys.lark").read_text(encoding="utf-8")


_PARSER_OPTIONS: dict[str, Any] = {
    "parser": "lalr",
    "strict": True,
    "propagate_positions": True,
    "maybe_placeholders": False,
}
# Options a loaded parser could take from its file that name code or change what it builds:
# always given here, never read from the cache.
_LOAD_OPTIONS: dict[str, Any] = {
    "postlex": None,
    "transformer": None,
    "lexer_callbacks": {},
    "tree_class": None,
    "_plugins": {},
    "regex": False,
    "use_bytes": False,
    "g_regex_flags": 0,
    "debug": False,
    "propagate_positions": True,
}
_CACHE_FORMAT = "facelsys parser cache 2"  # JSON data; version 1 was a pickle (never read)
MAX_CACHE_BYTES = 8 << 20


@cache
def parser() -> Lark:
    """The LALR parser. Building its tables takes 0.2-0.4 s, more than most programs take to
    compile, so the built tables are kept in the user's cache folder as JSON (Lark's own
    serialisation: plain data, which cannot run code when read) under a name that hashes
    the grammar and the versions; the file also carries that key, and is used only when it
    is a regular file (not a symlink) of this user that not everyone can write. A missing,
    stale, foreign or damaged file is rebuilt."""
    path = _cache_path()
    if path is not None:
        loaded = _load_cached(path)
        if loaded is not None:
            return loaded
    built = Lark(grammar_text(), **_PARSER_OPTIONS)
    if path is not None:
        _save_cached(built, path)
    return built


def _cache_key() -> str:
    text = f"{_CACHE_FORMAT}{grammar_text()}{lark.__version__}{sys.version_info[:2]}"
    return hashlib.sha256(text.encode()).hexdigest()


def _cache_path() -> Path | None:
    """`$XDG_CACHE_HOME/facelsys/parser-<hash>.json` (~/.cache by default); None when
    FACELSYS_NO_CACHE=1 or the folder cannot be made."""
    if os.environ.get("FACELSYS_NO_CACHE") == "1":
        return None
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    folder = Path(base) / "facelsys"
    try:
        folder.mkdir(parents=True, exist_ok=True, mode=0o700)
    except OSError:
        return None
    return folder / f"parser-{_cache_key()[:16]}.json"


def _load_cached(path: Path) -> Lark | None:
    """The parser from the cache file, or None when it is missing, not this user's own
    (owner, no group or other write permission), of another key, or not a parser."""
    try:
        if not stat.S_ISREG(os.lstat(path).st_mode):  # a symlink or special file: not ours
            return None
        with open_input(path, "the parser cache", MAX_CACHE_BYTES) as (handle, size):
            status = os.fstat(handle.fileno())
            if hasattr(os, "geteuid") and (status.st_uid != os.geteuid() or status.st_mode & 0o022):
                return None
            document = json.loads(read_limited(handle, path, size + 1, MAX_CACHE_BYTES))
        if (
            not isinstance(document, dict)
            or document.get("format") != _CACHE_FORMAT
            or document.get("key") != _cache_key()
        ):
            return None
        return Lark.__new__(Lark)._load(_untag(document["parser"]), **_LOAD_OPTIONS)
    except Exception:  # missing, damaged or foreign: build afresh and replace it
        return None


def _save_cached(built: Lark, path: Path) -> None:
    from lark.grammar import Rule
    from lark.lexer import TerminalDef

    data, memo = built.memo_serialize([TerminalDef, Rule])
    document = {
        "format": _CACHE_FORMAT,
        "key": _cache_key(),
        "parser": _tag({"data": data, "memo": memo}),
    }
    try:
        # Not through a symlink planted there; readable by all, writable by this user only.
        with atomic_write(path, "w", follow_symlinks=False, permissions=0o644) as out:
            json.dump(document, out, separators=(",", ":"))
    except (OSError, FacelsysError, TypeError, ValueError):
        return  # a read-only cache folder costs the build time, nothing else
    for old in path.parent.glob("parser-*.lark"):  # pickles of earlier versions: never read
        with contextlib.suppress(OSError):
            old.unlink()


# Lark's serialised tables use int dict keys and tuples, which JSON has not: tagged objects.
_ITEMS, _TUPLE = "\u0000items", "\u0000tuple"


def _tag(value: Any) -> Any:
    if isinstance(value, dict):
        if all(isinstance(key, str) and not key.startswith("\0") for key in value):
            return {key: _tag(item) for key, item in value.items()}
        return {_ITEMS: [[_tag(key), _tag(item)] for key, item in value.items()]}
    if isinstance(value, tuple):
        return {_TUPLE: [_tag(item) for item in value]}
    if isinstance(value, list):
        return [_tag(item) for item in value]
    if value is None or isinstance(value, (str, int, float, bool)):
        return value
    raise TypeError(f"cannot cache a {type(value).__name__}")


def _untag(value: Any) -> Any:
    if isinstance(value, dict):
        if len(value) == 1 and _ITEMS in value:
            return {_untag(key): _untag(item) for key, item in value[_ITEMS]}
        if len(value) == 1 and _TUPLE in value:
            return tuple(_untag(item) for item in value[_TUPLE])
        return {key: _untag(item) for key, item in value.items()}
    if isinstance(value, list):
        return [_untag(item) for item in value]
    return value


def _describe(terminal: str) -> str:
    if terminal in _TERMINAL_WORDS:
        return _TERMINAL_WORDS[terminal]
    try:
        pattern = parser().get_terminal(terminal).pattern
    except KeyError:
        return terminal
    if isinstance(pattern, PatternStr):
        return repr(pattern.value)
    return terminal.lower()


def _expected_text(expected: set[str]) -> str:
    words = sorted({_describe(t) for t in expected if not t.startswith("$")})
    if not words:
        return "the end of the file"
    if len(words) > 8:
        return ", ".join(words[:8]) + f" or one of {len(words) - 8} more"
    return ", ".join(words[:-1]) + (" or " if len(words) > 1 else "") + words[-1]


_CLOSERS = {"(": ")", "{": "}", "[": "]"}


def _open_bracket(text: str, line: int, column: int) -> str | None:
    """'unclosed ( at 9:21' for the innermost bracket still open before line:column."""
    stack: list[tuple[str, int, int]] = []
    for number, content in enumerate(text.split("\n")[:line], start=1):
        if number == line:
            content = content[: column - 1]
        in_string = False
        for position, char in enumerate(content, start=1):
            if char == '"':
                in_string = not in_string
            elif in_string:
                continue
            elif char == "#" and not re.match(r"#[0-9a-fA-F]+\b", content[position - 1 :]):
                break  # a comment (not a colour)
            elif char in _CLOSERS:
                stack.append((char, number, position))
            elif char in _CLOSERS.values() and stack and _CLOSERS[stack[-1][0]] == char:
                stack.pop()
    if not stack:
        return None
    char, number, position = stack[-1]
    return f"unclosed '{char}' at {number}:{position}"


def _syntax_error(error: UnexpectedInput, file: str, text: str = "") -> FlsysSyntaxError:
    line, column = max(error.line, 1), max(error.column, 1)
    if isinstance(error, UnexpectedToken):
        token = error.token
        if token.type == "$END":
            message = "unexpected end of file"
            width = 1
        else:
            message = f"unexpected {token.value!r}"
            width = max(1, len(str(token.value)))
        try:
            expected = set(error.interactive_parser.accepts())
        except Exception:  # lark computes this by simulation; fall back to the LALR state
            expected = set(error.expected)
        hint = f"expected {_expected_text(expected)}"
        # A misspelt keyword ('finaly', 'sed'): name the keyword it was meant to be.
        keywords = {w.strip("'") for w in map(_describe, expected) if w.startswith("'")}
        meant = did_you_mean(str(token.value), keywords & STATEMENT_KEYWORDS)
        if token.type != "$END" and meant:
            hint = f"{meant} ({hint})"
    elif isinstance(error, UnexpectedCharacters):
        message = f"unexpected character {error.char!r}"
        width = 1
        hint = f"expected {_expected_text(set(error.allowed or ()))}"
    elif isinstance(error, UnexpectedEOF):
        message = "unexpected end of file"
        width = 1
        hint = f"expected {_expected_text(set(error.expected))}"
    else:  # pragma: no cover - lark has no other kinds
        message, width, hint = str(error), 1, None
    unclosed = _open_bracket(text, line, column) if text else None
    if unclosed and hint and any(closer in hint for closer in ("')'", "'}'", "']'")):
        hint = f"{unclosed}; {hint}"
    span = Span(file, line, column, line, column + width)
    return FlsysSyntaxError(message, span, hint)


STATEMENT_KEYWORDS = frozenset(
    ("import", "seed", "generations", "random", "label", "paint", "param", "rule", "each",
     "at", "finally")
)  # fmt: skip


_FULL_LINE_COMMENT = re.compile(r"^([ \t]*)#[^\n]*", flags=re.MULTILINE)


def _blank_full_line_comments(text: str) -> str:
    """A line that starts with '#' is a comment, never a label's colour: blank it (keeping
    every line and column where it was) before the lexer sees it."""
    return _FULL_LINE_COMMENT.sub(
        lambda m: m.group(1) + " " * (len(m.group(0)) - len(m.group(1))), text
    )


def parse(text: str, file: str = "<string>") -> ast.Module:
    """Parse one file's text; raise `CompileError` listing the syntax errors found."""
    source = _blank_full_line_comments(text)
    try:
        tree = parser().parse(source)
    except UnexpectedInput:
        raise CompileError(_errors_by_statement(source, file), {file: text}) from None
    module = _Builder(file).transform(tree)
    too_deep = _too_deep(module)
    if too_deep:
        raise CompileError(too_deep, {file: text})
    return dataclasses.replace(module, warnings=tuple(_colour_comments(module, text)))


def _expression_children(e: ast.Expr) -> tuple[ast.Expr, ...]:
    if isinstance(e, ast.Unary):
        return (e.operand,)
    if isinstance(e, ast.Binary):
        return (e.left, e.right)
    if isinstance(e, ast.Chain):
        return e.operands
    if isinstance(e, ast.Call):
        return e.args
    return ()


def _statement_parts(s: ast.Statement) -> tuple[list[ast.Expr], list[ast.Action | ast.SchemeCall]]:
    """The expressions directly in a statement, and its top-level operators (or scheme
    calls, whose outputs are like an operator's)."""
    if isinstance(s, ast.SeedShape):
        return list(s.args), []
    if isinstance(s, ast.Paint):
        return [*s.label.args, *([s.where] if s.where is not None else [])], []
    if isinstance(s, ast.ParamDecl):
        return [e for e in (s.value, s.low, s.high) if e is not None], []
    if isinstance(s, ast.Rule):
        guard = [s.guard] if s.guard is not None else []
        return guard, [a.action for a in s.alternatives]
    if isinstance(s, ast.Step):
        return [], [item for item in s.items if isinstance(item, ast.SchemeCall)]
    return [], []


def _too_deep(module: ast.Module) -> list[FlsysError]:
    """A located error for each statement nested deeper than the limits allow (a place in
    it that is too deep, one for expressions and one for operators), found without
    recursion."""
    errors: list[FlsysError] = []
    for statement in module.statements:
        roots, actions = _statement_parts(statement)
        deep_expression: ast.Expr | None = None
        deep_action: ast.Action | None = None
        operators: list[tuple[ast.Action | ast.SchemeCall, int]] = [(a, 1) for a in actions]
        while operators:
            action, level = operators.pop()
            if level > MAX_OPERATOR_DEPTH and isinstance(action, ast.Action):
                deep_action = deep_action or action
                continue
            roots += [arg.value for arg in action.args]
            for out in action.outputs:
                target = out.target
                if isinstance(target, ast.Action):
                    operators.append((target, level + 1))
                elif isinstance(target, ast.LabelList):
                    roots += [e for ref in target.labels for e in ref.args]
                else:
                    roots += list(target.args)
        stack = [(e, 1) for e in roots]
        while stack and deep_expression is None:
            e, level = stack.pop()
            if level > MAX_EXPRESSION_DEPTH:
                deep_expression = e
                break
            stack += [(child, level + 1) for child in _expression_children(e)]
        if deep_action is not None:
            errors.append(
                FlsysDepthError(
                    f"operators nested deeper than {MAX_OPERATOR_DEPTH} levels",
                    deep_action.name_span,
                    "nested operators all run in one generation: give the inner faces a "
                    "label and rewrite them with a rule of that label, a generation later",
                )
            )
        if deep_expression is not None:
            at = deep_expression.span
            errors.append(
                FlsysDepthError(
                    f"expression nested deeper than {MAX_EXPRESSION_DEPTH} levels",
                    Span(at.file, at.line, at.column, at.line, at.column + 1),
                    "each 'not', '-', '^', function call or bracketed operation inside "
                    "another is a level (a chain like a + b + c or x or y or z is one): "
                    "simplify it, or compute a constant part in a param",
                )
            )
        if len(errors) >= MAX_SYNTAX_ERRORS:
            break
    return errors


# Right after a label's name, '#' then letters and digits up to the next space: a colour meant
# (#gg0000, #red) that the lexer took for a comment, since COLOR takes hex digits only.
_COLOUR_ATTEMPT = re.compile(r"[ \t]*(#[0-9A-Za-z]{3,8})(?=\s|$)")


def _colour_comments(module: ast.Module, text: str) -> list[FlsysWarning]:
    """A warning for each label declared without a colour but followed by a comment that
    looks like one: the label would silently get a palette colour."""
    lines = text.split("\n")
    warnings = []
    for s in module.statements:
        if not isinstance(s, ast.LabelDecl) or s.color is not None:
            continue
        line = lines[s.span.end_line - 1]
        match = _COLOUR_ATTEMPT.match(line, s.span.end_column - 1)
        if match is None:
            continue
        column = match.start(1) + 1
        warnings.append(
            FlsysWarning(
                f"'{match[1]}' after label '{s.name}' is read as a comment, not a colour",
                Span(module.file, s.span.end_line, column, s.span.end_line, match.end(1) + 1),
                "a colour is '#' and six hex digits 0-9 a-f, e.g. #cc0000; a comment after "
                "a label starts with '# ' (a space)",
            )
        )
    return warnings


def _errors_by_statement(text: str, file: str) -> list[FlsysSyntaxError]:
    """Recovery: every statement starts with a keyword at the start of a line, so parse each
    such chunk on its own and report the first error of each broken one (no cascades)."""
    lines = text.split("\n")
    lines = [line + "\n" for line in lines[:-1]] + lines[-1:]
    # A statement starts at column 1; an indented keyword continues the statement above.
    starts = [
        k
        for k, line in enumerate(lines)
        if line[:1].isalpha() and line.split(maxsplit=1)[0] in STATEMENT_KEYWORDS
    ]
    if not starts or starts[0] != 0:
        starts.insert(0, 0)
    bounds = [*starts, len(lines)]
    errors = []
    k = 0
    while k < len(starts):
        end, first_error = k + 1, None
        while True:
            chunk = "\n" * bounds[k] + "".join(lines[bounds[k] : bounds[end]])  # keep lines
            try:
                parser().parse(chunk)
                break
            except UnexpectedInput as error:
                first_error = first_error or error
                at_end = isinstance(error, UnexpectedEOF) or (
                    isinstance(error, UnexpectedToken) and error.token.type == "$END"
                )
                if at_end and end < len(starts):
                    end += 1  # the statement may go on past the next keyword line
                    continue
                # Stopped right at a statement's first token: the statement did not go on,
                # so the error is where the earlier line ended.
                starts_statement = error.column == 1 and error.line - 1 in bounds[k + 1 : end]
                errors.append(
                    _syntax_error(first_error if starts_statement else error, file, chunk)
                )
                if starts_statement:
                    end = k + 1
                break
        if len(errors) == MAX_SYNTAX_ERRORS:
            break
        k = end
    return errors or [FlsysSyntaxError("the file does not parse", Span(file, 1, 1, 1, 2))]


@v_args(meta=True)
class _Builder(Transformer_NonRecursive):
    """Lark tree -> AST, one method per grammar rule, bottom-up without recursion."""

    def __init__(self, file: str) -> None:
        super().__init__()
        self.file = file

    # -- helpers -------------------------------------------------------------------------
    def _span(self, meta: Any) -> Span:
        if getattr(meta, "empty", False):
            return Span(self.file, 1, 1, 1, 1)
        return Span(self.file, meta.line, meta.column, meta.end_line, meta.end_column)

    def _token_span(self, token: Token) -> Span:
        return Span(self.file, token.line, token.column, token.end_line, token.end_column)

    def _chain(self, meta: Any, ops: list[str], operands: list[Any]) -> ast.Expr:
        """`a op b` as a Binary; `a op b op c ...` (left-associative) as one Chain."""
        if len(operands) == 2:
            return ast.Binary(ops[0], operands[0], operands[1], self._span(meta))
        return ast.Chain(tuple(ops), tuple(operands), self._span(meta))

    def _fold(self, meta: Any, children: list[Any]) -> ast.Expr:
        """`a op b op c` (sum, product, comparison): operands with operator tokens between."""
        return self._chain(meta, [str(op) for op in children[1::2]], children[0::2])

    # -- module --------------------------------------------------------------------------
    def start(self, meta: Any, children: list[Any]) -> ast.Module:
        return ast.Module(self.file, tuple(children))

    def import_stmt(self, meta: Any, children: list[Any]) -> ast.Import:
        return ast.Import(_unquote(children[0]), self._span(meta))

    def seed_shape(self, meta: Any, children: list[Any]) -> ast.SeedShape:
        args = children[1] if len(children) > 1 else ()
        return ast.SeedShape(str(children[0]), tuple(args), self._span(meta))

    def seed_mesh(self, meta: Any, children: list[Any]) -> ast.SeedMesh:
        return ast.SeedMesh(_unquote(children[0]), self._span(meta))

    def generations_stmt(self, meta: Any, children: list[Any]) -> ast.Generations:
        return ast.Generations(float(children[0]), self._span(meta))

    def random_stmt(self, meta: Any, children: list[Any]) -> ast.RandomSeed:
        return ast.RandomSeed(float(children[0]), self._span(meta))

    def label_stmt(self, meta: Any, children: list[Any]) -> ast.LabelDecl:
        name = str(children[0])
        params: tuple[str, ...] = ()
        color = None
        for child in children[1:]:
            if isinstance(child, tuple):
                params = child
            else:
                color = str(child)
        return ast.LabelDecl(name, params, color, self._span(meta))

    def formals(self, meta: Any, children: list[Any]) -> tuple[str, ...]:
        return tuple(str(c) for c in children)

    def paint_stmt(self, meta: Any, children: list[Any]) -> ast.Paint:
        where = children[1] if len(children) > 1 else None
        return ast.Paint(children[0], where, self._span(meta))

    def where(self, meta: Any, children: list[Any]) -> ast.Expr:
        return children[0]

    def param_stmt(self, meta: Any, children: list[Any]) -> ast.ParamDecl:
        low = high = None
        if len(children) > 2:
            low, high = children[2]
        return ast.ParamDecl(str(children[0]), children[1], low, high, self._span(meta))

    def range(self, meta: Any, children: list[Any]) -> tuple[ast.Expr, ast.Expr]:
        return children[0], children[1]

    # -- rules ---------------------------------------------------------------------------
    def rule_stmt(self, meta: Any, children: list[Any]) -> ast.Rule:
        label_token = children[0]
        params: tuple[str, ...] = ()
        guard = None
        alternatives = []
        for child in children[1:]:
            if isinstance(child, tuple):
                params = child
            elif isinstance(child, ast.Alternative):
                alternatives.append(child)
            else:
                guard = child
        return ast.Rule(
            str(label_token),
            params,
            guard,
            tuple(alternatives),
            self._span(meta),
            self._token_span(label_token),
        )

    def guard(self, meta: Any, children: list[Any]) -> ast.Expr:
        return children[0]

    def alternative(self, meta: Any, children: list[Any]) -> ast.Alternative:
        weight = children[0] if len(children) == 2 else None
        return ast.Alternative(weight, children[-1], self._span(meta))

    def weight(self, meta: Any, children: list[Any]) -> float:
        return float(children[0])

    def action(self, meta: Any, children: list[Any]) -> ast.Action:
        name = children[0]
        args: tuple[ast.NamedArg, ...] = ()
        outputs: tuple[ast.Output, ...] = ()
        for child in children[1:]:
            if child and isinstance(child[0], ast.Output):
                outputs = child
            else:
                args = child
        return ast.Action(str(name), args, outputs, self._span(meta), self._token_span(name))

    nested = action

    def named_args(self, meta: Any, children: list[Any]) -> tuple[ast.NamedArg, ...]:
        return tuple(c for c in children if c is not None)

    def named_arg(self, meta: Any, children: list[Any]) -> ast.NamedArg:
        return ast.NamedArg(str(children[0]), children[1], self._span(meta))

    def outputs(self, meta: Any, children: list[Any]) -> tuple[ast.Output, ...]:
        return tuple(c for c in children if c is not None)

    def output(self, meta: Any, children: list[Any]) -> ast.Output:
        return ast.Output(str(children[0]), children[1], self._span(meta))

    def label_list(self, meta: Any, children: list[Any]) -> ast.LabelList:
        start = None
        labels = []
        for child in children:
            if isinstance(child, ast.LabelRef):
                labels.append(child)
            else:
                start = child
        return ast.LabelList(tuple(labels), start, self._span(meta))

    def start_phase(self, meta: Any, children: list[Any]) -> float | str:
        token = children[0]
        return "random" if token.type == "RANDOM" else float(token)

    def plain_label(self, meta: Any, children: list[Any]) -> ast.LabelRef:
        return ast.LabelRef(str(children[0]), (), self._span(meta))

    def parametric_label(self, meta: Any, children: list[Any]) -> ast.LabelRef:
        return ast.LabelRef(str(children[0]), tuple(children[1:]), self._span(meta))

    # -- steps ---------------------------------------------------------------------------
    def each_step(self, meta: Any, children: list[Any]) -> ast.Step:
        return ast.Step("each", None, children[0], self._span(meta))

    def at_step(self, meta: Any, children: list[Any]) -> ast.Step:
        return ast.Step("at", float(children[0]), children[1], self._span(meta))

    def finally_step(self, meta: Any, children: list[Any]) -> ast.Step:
        return ast.Step("finally", None, children[0], self._span(meta))

    def block(self, meta: Any, children: list[Any]) -> tuple[Any, ...]:
        return tuple(children)

    def rules_marker(self, meta: Any, children: list[Any]) -> ast.RulesMarker:
        return ast.RulesMarker(self._span(meta))

    def scheme_call(self, meta: Any, children: list[Any]) -> ast.SchemeCall:
        name = children[0]
        args: tuple[ast.NamedArg, ...] = ()
        outputs: tuple[ast.Output, ...] = ()
        times = 1.0
        for child in children[1:]:
            if isinstance(child, float):
                times = child
            elif child and isinstance(child[0], ast.Output):
                outputs = child
            else:
                args = child
        return ast.SchemeCall(
            str(name), args, outputs, times, self._span(meta), self._token_span(name)
        )

    def times(self, meta: Any, children: list[Any]) -> float:
        return float(children[0])

    # -- expressions ---------------------------------------------------------------------
    def or_expr(self, meta: Any, children: list[Any]) -> ast.Expr:
        return self._chain(meta, ["or"] * (len(children) - 1), children)

    def and_expr(self, meta: Any, children: list[Any]) -> ast.Expr:
        return self._chain(meta, ["and"] * (len(children) - 1), children)

    def not_(self, meta: Any, children: list[Any]) -> ast.Expr:
        return ast.Unary("not", children[0], self._span(meta))

    def comparison(self, meta: Any, children: list[Any]) -> ast.Expr:
        return self._fold(meta, children)

    sum = comparison
    product = comparison

    def neg(self, meta: Any, children: list[Any]) -> ast.Expr:
        return ast.Unary("-", children[0], self._span(meta))

    def power(self, meta: Any, children: list[Any]) -> ast.Expr:
        return ast.Binary("^", children[0], children[1], self._span(meta))

    def number(self, meta: Any, children: list[Any]) -> ast.Expr:
        return ast.Number(float(children[0]), self._span(meta))

    def true(self, meta: Any, children: list[Any]) -> ast.Expr:
        return ast.Bool(True, self._span(meta))

    def false(self, meta: Any, children: list[Any]) -> ast.Expr:
        return ast.Bool(False, self._span(meta))

    def name(self, meta: Any, children: list[Any]) -> ast.Expr:
        return ast.Name(str(children[0]), self._span(meta))

    def member(self, meta: Any, children: list[Any]) -> ast.Expr:
        return ast.Member(str(children[0]), str(children[1]), self._span(meta))

    def call(self, meta: Any, children: list[Any]) -> ast.Expr:
        return ast.Call(str(children[0]), tuple(children[1]), self._span(meta))

    def call_args(self, meta: Any, children: list[Any]) -> tuple[ast.Expr, ...]:
        return tuple(c for c in children if c is not None)

    def any_neighbour(self, meta: Any, children: list[Any]) -> ast.Expr:
        return ast.AnyNeighbour(str(children[0]), self._span(meta))

    def __default__(self, data: str, children: list[Any], meta: Any) -> Any:  # pragma: no cover
        raise AssertionError(f"grammar rule {data!r} has no AST builder")


def _unquote(token: Token) -> str:
    return str(token)[1:-1]


__all__ = ["Tree", "grammar_text", "parse", "parser"]
