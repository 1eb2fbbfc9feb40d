"""Pass 1: source text -> typed AST, with syntax errors located and explained.

The grammar is `grammar/flsys.lark`, installed as package data `facelsys.grammar`, parsed with
Lark's LALR parser in strict mode (no conflicts allowed). The AST is built as the parser
reduces, one builder per grammar rule (`_BUILDERS`, Lark's tree builder): no parse tree is
made, and every node's span runs from its first token to its last (brackets around a first or
last part included), taken from the tokens, which are all kept. On a syntax error the parser
skips ahead and goes on, so several errors are reported at once.

Depth. Lark's LALR parser keeps its stack in a list and builds bottom-up, without recursion,
so any nesting parses; a chain of one precedence level
(`a + b + c`, `x or y or z`) becomes one `ast.Chain` node, however long. Then the nesting is
measured (iteratively) against `facelsys.base.limits.MAX_EXPRESSION_DEPTH` and
`MAX_OPERATOR_DEPTH`, and deeper nesting is a located `FlsysDepthError`: every later pass
(checker, lowering, printer, evaluation, prediction, JSON) recurses once per level, and may,
since no tree it is given is deeper than that.
"""

from __future__ import annotations

import contextlib
import dataclasses
import gc
import hashlib
import json
import os
import re
import stat
import sys
from collections.abc import Iterator
from contextvars import ContextVar
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Any

import lark
from lark import Lark, Token
from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedInput, UnexpectedToken
from lark.lexer import PatternStr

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
from facelsys.compiler.paths import PathText, parse_paths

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
    "keep_all_tokens": True,  # the builders take spans from every token, brackets included
    "maybe_placeholders": False,
}
# Options a loaded parser could take from its file that name code or change what it builds:
# always given here, never read from the cache.
_LOAD_OPTIONS: dict[str, Any] = {
    "postlex": None,
    "transformer": None,
    "lexer_callbacks": {},
    "tree_class": None,  # given as the AST builder in `parser()`
    "_plugins": {},
    "regex": False,
    "use_bytes": False,
    "g_regex_flags": 0,
    "debug": False,
    "propagate_positions": False,
}
# JSON data; version 1 was a pickle (never read), 2 dropped the tokens the AST does not hold
_CACHE_FORMAT = "facelsys parser cache 3"
MAX_CACHE_BYTES = 8 << 20


@cache
def parser() -> Lark:
    """The LALR parser. Building its tables takes 0.2-0.4 s, more than most programs take to
    compile, so the built tables are kept in the user's cache folder as JSON (Lark's own
    serialisation: plain data, which cannot run code when read) under a name that hashes
    the grammar and the versions; the file also carries that key, and is used only when it
    is a regular file (not a symlink) of this user that not everyone can write. A missing,
    stale, foreign or damaged file is rebuilt. Either way the parser is made from the
    tables, with the AST builders as Lark's tree builder (`_build`)."""
    path = _cache_path()
    if path is not None:
        loaded = _load_cached(path)
        if loaded is not None:
            return loaded
    tables = _tables(Lark(grammar_text(), **_PARSER_OPTIONS))
    if path is not None:
        _save_cached(tables, path)
    return _from_tables(tables)


def _tables(built: Lark) -> dict[str, Any]:
    """A built parser's tables, as Lark serialises them (plain data)."""
    from lark.grammar import Rule
    from lark.lexer import TerminalDef

    data, memo = built.memo_serialize([TerminalDef, Rule])
    return {"data": data, "memo": memo}


def _from_tables(tables: dict[str, Any]) -> Lark:
    return Lark.__new__(Lark)._load(tables, **{**_LOAD_OPTIONS, "tree_class": _build})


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
        return _from_tables(_untag(document["parser"]))
    except Exception:  # missing, damaged or foreign: build afresh and replace it
        return None


def _save_cached(tables: dict[str, Any], path: Path) -> None:
    document = {"format": _CACHE_FORMAT, "key": _cache_key(), "parser": _tag(tables)}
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


@contextlib.contextmanager
def paused_collection() -> Iterator[None]:
    """Python's cycle collector paused while a pass builds its tree: the AST and the IR hold
    no cycles, and a collection every few hundred new nodes walks every node made so far
    (a third of a 100k-term program's lowering, a half of its parse)."""
    collecting = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if collecting:
            gc.enable()


def parse(text: str, file: str = "<string>") -> ast.Module:
    """Parse one file's text; raise `CompileError` listing the syntax errors found."""
    source = _blank_full_line_comments(text)
    named = _FILE.set(file)
    try:
        with paused_collection():
            module = parser().parse(source)
    except UnexpectedInput:
        raise CompileError(_errors_by_statement(source, file), {file: text}) from None
    finally:
        _FILE.reset(named)
    too_deep = _too_deep(module)
    if too_deep:
        raise CompileError(too_deep, {file: text})
    module, errors = _read_paths(module)
    if errors:
        raise CompileError(errors, {file: text})
    return dataclasses.replace(module, warnings=tuple(_colour_comments(module, text)))


def _read_paths(module: ast.Module) -> tuple[ast.Module, list[FlsysError]]:
    """The module with each paint line's path list read (`compiler.paths`), and the first
    error of each list that does not read."""
    if not any(isinstance(s, ast.PathPaint) for s in module.statements):
        return module, []
    statements: list[ast.Statement] = []
    errors: list[FlsysError] = []
    for s in module.statements:
        if isinstance(s, ast.PathPaint) and isinstance(s.paths, PathText):
            try:
                s = dataclasses.replace(s, paths=parse_paths(s.paths))
            except FlsysError as error:
                errors.append(error)
                if len(errors) >= MAX_SYNTAX_ERRORS:
                    break
        statements.append(s)
    return dataclasses.replace(module, statements=tuple(statements)), errors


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
    if isinstance(s, ast.PathPaint):
        return list(s.label.args), []
    if isinstance(s, ast.ParamDecl):
        return [e for e in (s.value, s.low, s.high) if e is not None], []
    if isinstance(s, ast.LabelDecl) and s.shades is not None:
        return [e for e in (s.shades.low, s.shades.high) if e is not None], []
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
        if not isinstance(s, ast.LabelDecl) or s.color is not None or s.shades is not None:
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


class _Part:
    """What a grammar rule that is not an AST node builds (a tuple of arguments, a guard's
    expression, a bracketed expression), with the span it covers: a rule around it starts
    or ends where it does (`(a + b) * c` starts at its bracket)."""

    __slots__ = ("span", "value")

    def __init__(self, value: Any, span: Span) -> None:
        self.value = value
        self.span = span


_FILE: ContextVar[str] = ContextVar("flsys_file", default="<string>")  # the file being parsed


def _span(children: list[Any]) -> Span:
    """From the first child's start to the last child's end (tokens, AST nodes or parts)."""
    first, last = children[0], children[-1]
    if isinstance(first, Token):
        line, column = first.line, first.column
    else:
        line, column = first.span.line, first.span.column
    if isinstance(last, Token):
        return Span(_FILE.get(), line, column, last.end_line, last.end_column)
    return Span(_FILE.get(), line, column, last.span.end_line, last.span.end_column)


def _token_span(token: Token) -> Span:
    return Span(_FILE.get(), token.line, token.column, token.end_line, token.end_column)


def _value(child: Any) -> Any:
    return child.value if isinstance(child, _Part) else child


def _kept(children: list[Any]) -> list[Any]:
    """The children that carry meaning: parts unwrapped, AST nodes, and named tokens; the
    keywords and punctuation (kept for their positions) dropped."""
    return [_value(c) for c in children if not isinstance(c, Token) or c.type in _NAMED]


# Terminals a rule keeps as a value (a name, a number, an operator), not only for its place.
_NAMED = frozenset(("NAME", "NUMBER", "STRING", "COLOR", "COMPARE", "ADD", "MUL"))


class _Spliced:
    """An EBNF helper rule's children (`("," arg)*`), which Lark splices into its parent's."""

    __slots__ = ("children",)

    def __init__(self, children: list[Any]) -> None:
        self.children = children


def _build(rule: str, children: list[Any]) -> Any:
    """Lark's tree builder (its `tree_class`): the AST node (or part) for one grammar rule,
    built as the parser reduces it, bottom-up, with every token kept for the spans."""
    builder = _BUILDERS.get(rule)
    return _Spliced(children) if builder is None else builder(children)


def _chain(children: list[Any]) -> ast.Expr:
    """`a op b` as a Binary, `a op b op c ...` (left-associative) as one Chain: operands with
    operator tokens between them."""
    span = _span(children)
    operands = [_value(c) for c in children[0::2]]
    ops = [str(op) for op in children[1::2]]
    if len(operands) == 2:
        return ast.Binary(ops[0], operands[0], operands[1], span)
    return ast.Chain(tuple(ops), tuple(operands), span)


def _module(children: list[Any]) -> ast.Module:
    return ast.Module(_FILE.get(), tuple(_value(c) for c in children))


_PAINT_AT = re.compile(r"at([ \t\f\r\n]+)([0-9]+|final)")


def _paint_at(children: list[Any]) -> ast.PathPaint:
    """`paint L at K on PATHS`: the paths' text kept with its place, read after Lark."""
    when, paths = children[2], children[-1]
    match = _PAINT_AT.match(str(when))
    assert match is not None  # the token's own pattern
    number = match[2]
    before = str(when)[: match.start(2)]
    line = when.line + before.count("\n")
    column = (len(before) - before.rfind("\n")) if "\n" in before else when.column + len(before)
    at_span = Span(_FILE.get(), line, column, line, column + len(number))
    at: float | str = "final" if number == "final" else float(number)
    where = PathText(str(paths), _FILE.get(), paths.line, paths.column)
    return ast.PathPaint(children[1], at, at_span, where, _span(children))


def _seed_shape(children: list[Any]) -> ast.SeedShape:
    args = _value(children[2]) if len(children) > 2 else ()
    return ast.SeedShape(str(children[1]), args, _span(children))


def _label(children: list[Any]) -> ast.LabelDecl:
    params: tuple[str, ...] = ()
    color = None
    shades = None
    for child in children[2:]:
        if isinstance(child, Token):
            color = str(child)
        elif isinstance(child, ast.Shades):
            shades = child
        else:
            params = child.value
    return ast.LabelDecl(str(children[1]), params, color, _span(children), shades)


def _shades(ramp: bool) -> Any:
    """The builder of a label's palette or ramp: its colour tokens (with their places) and
    a ramp's range."""

    def build(children: list[Any]) -> ast.Shades:
        colors = [c for c in children if isinstance(c, Token) and c.type == "COLOR"]
        bounds = next((_value(c) for c in children if isinstance(c, _Part)), (None, None))
        return ast.Shades(
            tuple(str(c) for c in colors),
            tuple(_token_span(c) for c in colors),
            ramp,
            *bounds,
            _span(children),
        )

    return build


def _param(children: list[Any]) -> ast.ParamDecl:
    low, high = _value(children[4]) if len(children) > 4 else (None, None)
    return ast.ParamDecl(str(children[1]), _value(children[3]), low, high, _span(children))


def _rule(children: list[Any]) -> ast.Rule:
    params: tuple[str, ...] = ()
    guard = None
    alternatives = []
    for child in children[2:]:
        if isinstance(child, ast.Alternative):
            alternatives.append(child)
        elif isinstance(child, _Part):
            if isinstance(child.value, tuple):
                params = child.value
            else:
                guard = child.value
    label = children[1]
    return ast.Rule(
        str(label), params, guard, tuple(alternatives), _span(children), _token_span(label)
    )


def _arguments_and_outputs(
    children: list[Any],
) -> tuple[tuple[ast.NamedArg, ...], tuple[ast.Output, ...], float]:
    """An operator's or scheme's `(named: args)`, `{ role: outputs }` and `times N`, told
    apart by what they hold (an empty `{}` gives no outputs, and keeps the arguments)."""
    args: tuple[ast.NamedArg, ...] = ()
    outputs: tuple[ast.Output, ...] = ()
    times = 1.0
    for child in children[1:]:
        if isinstance(child.value, _Outputs):
            outputs = child.value.items
        elif isinstance(child.value, float):
            times = child.value
        else:
            args = child.value
    return args, outputs, times


class _Outputs:
    """The role outputs of a `{ ... }`, told apart from the `( ... )` arguments beside it."""

    __slots__ = ("items",)

    def __init__(self, items: tuple[ast.Output, ...]) -> None:
        self.items = items


def _action(children: list[Any]) -> ast.Action:
    args, outputs, _ = _arguments_and_outputs(children)
    name = children[0]
    return ast.Action(str(name), args, outputs, _span(children), _token_span(name))


def _scheme_call(children: list[Any]) -> ast.SchemeCall:
    args, outputs, times = _arguments_and_outputs(children)
    name = children[0]
    return ast.SchemeCall(str(name), args, outputs, times, _span(children), _token_span(name))


def _label_list(children: list[Any]) -> ast.LabelList:
    start = None
    labels = []
    for child in children[1:]:
        if isinstance(child, ast.LabelRef):
            labels.append(child)
        elif isinstance(child, _Part):
            start = child.value
    return ast.LabelList(tuple(labels), start, _span(children))


def _start_phase(children: list[Any]) -> _Part:
    token = children[1]
    return _Part("random" if token.type == "RANDOM" else float(token), _span(children))


def _part(function: Any) -> Any:
    """A builder of a part: `function` of the kept children, with the span of all."""
    return lambda children: _Part(function(_kept(children)), _span(children))


def _node(function: Any) -> Any:
    """A builder of an AST node: `function(kept children, span)`."""
    return lambda children: function(_kept(children), _span(children))


def _bracketed(children: list[Any]) -> _Part:
    """`( expr )`: the expression, covering its brackets."""
    return _Part(_value(children[1]), _span(children))


# One builder per grammar rule (by the rule's name or alias), bottom-up without recursion.
_BUILDERS: dict[str, Any] = {
    "start": _module,
    "import_stmt": _node(lambda k, span: ast.Import(_unquote(k[0]), span)),
    "seed_shape": _seed_shape,
    "seed_mesh": _node(lambda k, span: ast.SeedMesh(_unquote(k[0]), span)),
    "generations_stmt": _node(lambda k, span: ast.Generations(float(k[0]), span)),
    "random_stmt": lambda c: ast.RandomSeed(float(c[1]), _span(c)),  # 'random' is RANDOM
    "label_stmt": _label,
    "ramp": _shades(ramp=True),
    "palette": _shades(ramp=False),
    "formals": _part(lambda k: tuple(str(name) for name in k)),
    "paint_stmt": _node(lambda k, span: ast.Paint(k[0], k[1] if len(k) > 1 else None, span)),
    "paint_at": _paint_at,
    "where": _part(lambda k: k[0]),
    "param_stmt": _param,
    "range": _part(lambda k: (k[0], k[1])),
    "rule_stmt": _rule,
    "guard": _part(lambda k: k[0]),
    "alternative": _node(
        lambda k, span: ast.Alternative(k[0] if len(k) == 2 else None, k[-1], span)
    ),
    "weight": _part(lambda k: float(k[0])),
    "action": _action,
    "nested": _action,
    "named_args": _part(tuple),
    "named_arg": _node(lambda k, span: ast.NamedArg(str(k[0]), k[1], span)),
    "outputs": _part(lambda k: _Outputs(tuple(k))),
    "output": _node(lambda k, span: ast.Output(str(k[0]), k[1], span)),
    "label_list": _label_list,
    "start_phase": _start_phase,
    "plain_label": _node(lambda k, span: ast.LabelRef(str(k[0]), (), span)),
    "parametric_label": _node(lambda k, span: ast.LabelRef(str(k[0]), tuple(k[1:]), span)),
    "each_step": _node(lambda k, span: ast.Step("each", None, k[0], span)),
    "at_step": _node(lambda k, span: ast.Step("at", float(k[0]), k[1], span)),
    "finally_step": _node(lambda k, span: ast.Step("finally", None, k[0], span)),
    "block": _part(tuple),
    "rules_marker": lambda c: ast.RulesMarker(_span(c)),
    "scheme_call": _scheme_call,
    "times": _part(lambda k: float(k[0])),
    "or_expr": _chain,
    "and_expr": _chain,
    "not_": _node(lambda k, span: ast.Unary("not", k[0], span)),
    "comparison": _chain,
    "sum": _chain,
    "product": _chain,
    "neg": _node(lambda k, span: ast.Unary("-", k[0], span)),
    "power": lambda c: ast.Binary("^", _value(c[0]), _value(c[2]), _span(c)),
    "number": lambda c: ast.Number(float(c[0]), _token_span(c[0])),
    "true": lambda c: ast.Bool(True, _span(c)),
    "false": lambda c: ast.Bool(False, _span(c)),
    "name": lambda c: ast.Name(str(c[0]), _token_span(c[0])),
    "member": _node(lambda k, span: ast.Member(str(k[0]), str(k[1]), span)),
    "call": _node(lambda k, span: ast.Call(str(k[0]), k[1], span)),
    "call_args": _part(tuple),
    "any_neighbour": _node(lambda k, span: ast.AnyNeighbour(str(k[0]), span)),
    "atom": _bracketed,
}


def _unquote(token: Token) -> str:
    return str(token)[1:-1]


__all__ = ["grammar_text", "parse", "parser"]
