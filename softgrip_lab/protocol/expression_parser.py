"""The tokenizer and recursive-descent parser behind :mod:`softgrip_lab.protocol.expressions`.

A hand parser rather than ``ast.parse(text, mode="eval")`` and a whitelist walk: the grammar is
exactly the documented one (nothing Python accepts slips through by accident), every message
points at the column of the offending token of the user's own field, and refusals can say what
to write instead (``^`` -> ``**``, ``=`` -> ``==``, ``sqr`` -> ``sqrt``). User text is never
given to ``eval``, ``exec`` or ``compile``. Precedence is Python's, loosest first::

    or < and < not < comparisons (chained, as in Python) < + - < * / < unary + - < ** < atoms

``**`` is right-associative and binds tighter than a unary minus on its left (``-2**2 == -4``)
but not on its right (``2**-1 == 0.5``). Types are checked while parsing: arithmetic and
functions take numbers, ``and or not`` take conditions, and a comparison makes a condition.
"""

from __future__ import annotations

import keyword
import math
import re
from collections.abc import Callable
from dataclasses import dataclass

from softgrip_lab.core.errors import ConfigError
from softgrip_lab.core.names import did_you_mean
from softgrip_lab.protocol.expression_nodes import (
    FUNCTIONS,
    Binary,
    Call,
    Compare,
    Logic,
    Name,
    Node,
    Not,
    Num,
    Unary,
)

_Level = Callable[[], Node]
# Parsing and evaluation recurse; these bounds keep both far below Python's recursion limit
# (a field of a protocol is a line, not a program).
MAX_TOKENS = 200
MAX_DEPTH = 32  # brackets, call arguments, signs and 'not' inside one another


class ExpressionError(ConfigError):
    """An invalid expression (exit 2): where, the text, the 0-based column and what is wrong."""

    def __init__(self, where: str, text: str, column: int, reason: str) -> None:
        self.where, self.text, self.column, self.reason = where, text, column, reason
        # One line, one column per character, so that the caret sits under the culprit.
        flat = "".join(" " if c.isspace() else c for c in text)
        caret = " " * column + "^"
        super().__init__(f"{where}, column {column + 1}: {reason}\n    {flat}\n    {caret}")


@dataclass(frozen=True)
class Token:
    """One token: ``kind`` is num, name, op or end; ``pos`` its 0-based column in the field."""

    kind: str
    text: str
    pos: int


_NUMBER = re.compile(r"(?:\d+\.\d*|\.\d+|\d+)(?:[eE][+-]?\d+)?")
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_OPS = ("**", "<=", ">=", "==", "!=", "<", ">", "+", "-", "*", "/", "(", ")", ",", "=")
_WORD_OPS = frozenset({"and", "or", "not"})
_COMPARE = frozenset({"<", "<=", ">", ">=", "==", "!="})
# What to write instead, for characters people reach for from other languages.
_REFUSED = {
    "//": "'//' (floor division) is not supported; write '/'",
    "^": "'^' is not a power; write '**'",
    "%": "'%' (remainder) is not supported",
    "&": "write 'and' instead of '&'",
    "|": "write 'or' instead of '|'",
    "!": "write 'not' instead of '!'",
    ".": "attribute access ('.') is not allowed",
    "[": "subscripts ('[') are not allowed",
    "'": "strings are not allowed",
    '"': "strings are not allowed",
}
_SYMBOLS = sorted([*_OPS, *_REFUSED], key=len, reverse=True)


def tokenize(source: str, start: int, end: int, where: str, shown: str) -> list[Token]:
    """The tokens of ``source[start:end]``, positions counted in ``source``; ends with ``end``."""
    tokens, pos = [], start
    while pos < end:
        if source[pos].isspace():
            pos += 1
            continue
        token = _token_at(source, pos, end, where, shown)
        tokens.append(token)
        pos += len(token.text)
    tokens.append(Token("end", "", end))
    return tokens


def _token_at(source: str, pos: int, end: int, where: str, shown: str) -> Token:
    for regex, kind in ((_NUMBER, "num"), (_NAME, "name")):
        found = regex.match(source, pos, end)
        if found:
            word = found.group()
            if kind == "name" and word in _WORD_OPS:
                return Token("op", word, pos)
            if kind == "name" and keyword.iskeyword(word):
                raise ExpressionError(
                    where, shown, pos, f"'{word}' is not allowed in an expression"
                )
            return Token(kind, word, pos)
    for text in _SYMBOLS:  # longest first: "!=" is an operator, "!" alone a refusal
        if source.startswith(text, pos, end):
            if text in _REFUSED:
                raise ExpressionError(where, shown, pos, _REFUSED[text])
            return Token("op", text, pos)
    raise ExpressionError(where, shown, pos, f"character '{source[pos]}' is not allowed here")


class Parser:
    """Recursive descent over the tokens, one method per precedence level."""

    def __init__(self, tokens: list[Token], where: str, shown: str) -> None:
        self.tokens, self.where, self.shown, self.index = tokens, where, shown, 0
        self.depth = 0

    def parse(self) -> Node:
        """The whole expression; anything left over is an error."""
        node = self.or_()
        if self.peek().kind != "end":
            raise self.unexpected(self.peek(), "an operator or the end of the expression")
        return node

    # --- helpers --------------------------------------------------------------------------

    def peek(self) -> Token:
        return self.tokens[self.index]

    def take(self) -> Token:
        token = self.tokens[self.index]
        self.index += 1
        return token

    def at(self, *ops: str) -> bool:
        return self.peek().kind == "op" and self.peek().text in ops

    def error(self, pos: int, reason: str) -> ExpressionError:
        return ExpressionError(self.where, self.shown, pos, reason)

    def unexpected(self, token: Token, expected: str) -> ExpressionError:
        if token.kind == "end":
            return self.error(token.pos, f"the expression ends too early: expected {expected}")
        if token.text == "=":
            return self.error(token.pos, "'=' assigns; compare with '=='")
        return self.error(token.pos, f"expected {expected}, got '{token.text}'")

    def nested(self, pos: int, level: _Level) -> Node:
        """``level()``, one level deeper: the depth is bounded so that no recursion overflows."""
        self.depth += 1
        if self.depth > MAX_DEPTH:
            raise self.error(pos, f"the expression nests deeper than {MAX_DEPTH} levels")
        node = level()
        self.depth -= 1
        return node

    def need(self, node: Node, kind: str, user: str) -> Node:
        """``node`` itself, if it is of ``kind`` (number or bool) as ``user`` requires."""
        if node.kind != kind:
            wanted, got = (
                ("a number", "a condition") if kind == "number" else ("a condition", "a number")
            )
            raise self.error(node.pos, f"{user} needs {wanted} here, not {got}")
        return node

    # --- the grammar, loosest first -------------------------------------------------------

    def or_(self) -> Node:
        return self.nested(self.peek().pos, lambda: self.logic("or", self.and_))

    def and_(self) -> Node:
        return self.logic("and", self.not_)

    def logic(self, op: str, operand: _Level) -> Node:
        operands = [operand()]
        while self.at(op):
            self.take()
            operands.append(operand())
        if len(operands) == 1:
            return operands[0]
        checked = tuple(self.need(node, "bool", f"'{op}'") for node in operands)
        return Logic(op, checked, operands[0].pos)

    def not_(self) -> Node:
        if not self.at("not"):
            return self.comparison()
        token = self.take()
        return Not(self.need(self.nested(token.pos, self.not_), "bool", "'not'"), token.pos)

    def comparison(self) -> Node:
        operands, ops = [self.binary(("+", "-"), self.term)], []
        while self.at(*_COMPARE):
            ops.append(self.take().text)
            operands.append(self.binary(("+", "-"), self.term))
        if not ops:
            return operands[0]
        checked = tuple(self.need(node, "number", f"'{ops[0]}'") for node in operands)
        return Compare(tuple(ops), checked, operands[0].pos)

    def term(self) -> Node:
        return self.binary(("*", "/"), self.unary)

    def binary(self, ops: tuple[str, ...], operand: _Level) -> Node:
        left = operand()
        while self.at(*ops):
            op = self.take().text
            right = self.need(operand(), "number", f"'{op}'")
            left = Binary(op, self.need(left, "number", f"'{op}'"), right, left.pos)
        return left

    def unary(self) -> Node:
        if not self.at("+", "-"):
            return self.power()
        token = self.take()
        operand = self.nested(token.pos, self.unary)
        return Unary(token.text, self.need(operand, "number", f"'{token.text}'"), token.pos)

    def power(self) -> Node:
        base = self.atom()
        if not self.at("**"):
            return base
        self.take()
        exponent = self.need(self.unary(), "number", "'**'")
        return Binary("**", self.need(base, "number", "'**'"), exponent, base.pos)

    def atom(self) -> Node:
        token = self.take()
        if token.kind == "num":
            return self.number(token)
        if token.kind == "name":
            return self.call(token) if self.at("(") else self.name(token)
        if token.text == "(":
            inner = self.or_()
            if not self.at(")"):
                raise self.unexpected(
                    self.peek(), f"')' to close the '(' at column {token.pos + 1}"
                )
            self.take()
            return inner
        raise self.unexpected(token, "a number, a name or '('")

    def number(self, token: Token) -> Node:
        value = float(token.text)
        if not math.isfinite(value):
            raise self.error(token.pos, f"the number {token.text} is too large")
        return Num(value, token.pos)

    def name(self, token: Token) -> Node:
        if token.text in FUNCTIONS:
            raise self.error(token.pos, f"'{token.text}' is a function: call it, {token.text}(...)")
        return Name(token.text, token.pos)

    def call(self, token: Token) -> Node:
        func = token.text
        if func not in FUNCTIONS:
            hint = did_you_mean(func, FUNCTIONS) or f"; the functions are {', '.join(FUNCTIONS)}"
            raise self.error(token.pos, f"unknown function '{func}'{hint}")
        self.take()  # the "("
        args = [] if self.at(")") else self.arguments(func)
        self.take()  # the ")", checked by arguments()
        low, high = FUNCTIONS[func].arity
        if not low <= len(args) <= (high if high is not None else len(args)):
            count = f"exactly {low}" if low == high else f"at least {low}"
            plural = "" if low == 1 else "s"
            raise self.error(token.pos, f"{func}() takes {count} argument{plural}, got {len(args)}")
        return Call(func, tuple(args), token.pos)

    def arguments(self, func: str) -> list[Node]:
        args = []
        while True:
            arg = self.or_()
            if self.at("=") and isinstance(arg, Name):
                raise self.error(arg.pos, f"{func}() takes no keyword arguments ('{arg.id}=')")
            args.append(self.need(arg, "number", f"{func}()"))
            if self.at(")"):
                return args
            if not self.at(","):
                raise self.unexpected(self.peek(), f"',' or ')' in the call to {func}()")
            self.take()


def parse_node(source: str, start: int, end: int, where: str, shown: str) -> Node:
    """The tree of ``source[start:end]``; messages quote ``shown``, ``source`` column for column."""
    tokens = tokenize(source, start, end, where, shown)
    if tokens[0].kind == "end":
        raise ExpressionError(where, shown, start, "the expression is empty")
    if len(tokens) > MAX_TOKENS + 1:
        reason = f"the expression is longer than {MAX_TOKENS} numbers, names and operators"
        raise ExpressionError(where, shown, tokens[MAX_TOKENS].pos, reason)
    return Parser(tokens, where, shown).parse()
