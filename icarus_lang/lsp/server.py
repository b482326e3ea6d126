"""``icarus lsp``: the language server, pygls features over :mod:`icarus_lang.lsp.analysis`.

Each open document is analysed once per version (parse and check take
milliseconds for a plan file) and its diagnostics published; hover,
definition, references, completion and the outline read that analysis.
Positions cross the protocol in the client's units (UTF-16 unless it asked
for another encoding) and are code points everywhere else.
"""

from __future__ import annotations

from urllib.parse import unquote, urlparse

from lsprotocol import types as lsp
from pygls.lsp.server import LanguageServer

import icarus_lang

from ..world import Vocabulary
from .analysis import Analysis, analyse, completions, hover
from .index import Token

SEVERITY = {"error": lsp.DiagnosticSeverity.Error, "warning": lsp.DiagnosticSeverity.Warning}
COMPLETION_KIND = {
    "plan": lsp.CompletionItemKind.Function, "sensor": lsp.CompletionItemKind.Variable,
    "action": lsp.CompletionItemKind.Event, "fact": lsp.CompletionItemKind.Struct,
    "builtin": lsp.CompletionItemKind.Operator, "keyword": lsp.CompletionItemKind.Keyword,
    "field": lsp.CompletionItemKind.Field, "variable": lsp.CompletionItemKind.Variable,
}


def to_client(text: str, character: int, encoding: str) -> int:
    """A code-point column of a line as the client counts it (UTF-8 bytes, UTF-16 units or code points)."""
    prefix = text[:character]
    if encoding == lsp.PositionEncodingKind.Utf8:
        return len(prefix.encode("utf-8"))
    if encoding == lsp.PositionEncodingKind.Utf32:
        return len(prefix)
    return len(prefix.encode("utf-16-le")) // 2


def markdown(text: str) -> lsp.MarkupContent:
    return lsp.MarkupContent(kind=lsp.MarkupKind.Markdown, value=text)


def from_client(text: str, units: int, encoding: str) -> int:
    """The code-point column of a line at which the client's ``units`` are used up."""
    for character in range(len(text) + 1):
        if to_client(text, character, encoding) >= units:
            return character
    return len(text)


class IcarusServer(LanguageServer):
    """The documents' analyses, against one world's vocabulary."""

    def __init__(self, vocabulary: Vocabulary):
        super().__init__("icarus", icarus_lang.__version__)
        self.vocabulary = vocabulary
        self.analyses: dict[str, Analysis] = {}

    def analysis(self, uri: str) -> Analysis:
        source = self.workspace.get_text_document(uri).source
        cached = self.analyses.get(uri)
        if cached is None or cached.source != source:
            path = unquote(urlparse(uri).path) or uri
            cached = self.analyses[uri] = analyse(source, path, self.vocabulary)
        return cached

    @property
    def encoding(self) -> str:
        return self.server_capabilities.position_encoding or lsp.PositionEncodingKind.Utf16

    def position(self, analysis: Analysis, line: int, character: int) -> lsp.Position:
        lines = analysis.index.lines
        text = lines[line] if 0 <= line < len(lines) else ""
        return lsp.Position(line, to_client(text, character, self.encoding))

    def cursor(self, analysis: Analysis, position: lsp.Position) -> tuple[int, int]:
        lines = analysis.index.lines
        text = lines[position.line] if 0 <= position.line < len(lines) else ""
        return position.line, from_client(text, position.character, self.encoding)

    def token_range(self, analysis: Analysis, token: Token) -> lsp.Range:
        return lsp.Range(self.position(analysis, token.line, token.start),
                         self.position(analysis, token.line, token.end))

    def publish(self, uri: str, version: int | None) -> None:
        analysis = self.analysis(uri)
        last = max(len(analysis.index.lines) - 1, 0)
        diagnostics = []
        for d in analysis.diagnostics:
            # Spans count from 1 and end after their last character; an error at the end of the file
            # points one past its last line, which an editor shows on that line.
            line, end_line = min(d.span.line - 1, last), min(d.span.end_line - 1, last)
            end = d.span.end_column - 1 if (end_line, d.span.end_column) > (line, d.span.column) else d.span.column
            message = f"{d.message}\nhint: {d.hint}" if d.hint else d.message
            where = lsp.Range(self.position(analysis, line, d.span.column - 1), self.position(analysis, end_line, end))
            diagnostics.append(lsp.Diagnostic(range=where, message=message, severity=SEVERITY[d.severity],
                                              source="icarus"))
        self.text_document_publish_diagnostics(lsp.PublishDiagnosticsParams(uri=uri, diagnostics=diagnostics, version=version))


def make_server(vocabulary: Vocabulary) -> IcarusServer:
    """A server checking plan files against ``vocabulary``; ``start_io()`` runs it on stdin and stdout."""
    server = IcarusServer(vocabulary)

    @server.feature(lsp.TEXT_DOCUMENT_DID_OPEN)
    def did_open(ls: IcarusServer, params: lsp.DidOpenTextDocumentParams) -> None:
        ls.publish(params.text_document.uri, params.text_document.version)

    @server.feature(lsp.TEXT_DOCUMENT_DID_CHANGE)
    def did_change(ls: IcarusServer, params: lsp.DidChangeTextDocumentParams) -> None:
        ls.publish(params.text_document.uri, params.text_document.version)

    @server.feature(lsp.TEXT_DOCUMENT_DID_CLOSE)
    def did_close(ls: IcarusServer, params: lsp.DidCloseTextDocumentParams) -> None:
        ls.analyses.pop(params.text_document.uri, None)
        ls.text_document_publish_diagnostics(lsp.PublishDiagnosticsParams(uri=params.text_document.uri, diagnostics=[]))

    @server.feature(lsp.TEXT_DOCUMENT_HOVER)
    def on_hover(ls: IcarusServer, params: lsp.HoverParams) -> lsp.Hover | None:
        analysis = ls.analysis(params.text_document.uri)
        found = hover(analysis, ls.vocabulary, *ls.cursor(analysis, params.position))
        if found is None:
            return None
        token, text = found
        return lsp.Hover(contents=markdown(text), range=ls.token_range(analysis, token))

    def locations(ls: IcarusServer, uri: str, tokens: list[Token]) -> list[lsp.Location]:
        analysis = ls.analysis(uri)
        return [lsp.Location(uri=uri, range=ls.token_range(analysis, token)) for token in tokens]

    def name_at(ls: IcarusServer, uri: str, position: lsp.Position) -> str | None:
        analysis = ls.analysis(uri)
        token = analysis.index.token_at(*ls.cursor(analysis, position))
        return token.text if token is not None and token.kind == "name" else None

    @server.feature(lsp.TEXT_DOCUMENT_DEFINITION)
    def definition(ls: IcarusServer, params: lsp.DefinitionParams) -> list[lsp.Location]:
        name = name_at(ls, params.text_document.uri, params.position)
        index = ls.analysis(params.text_document.uri).index
        return locations(ls, params.text_document.uri, index.definitions(name)) if name else []

    @server.feature(lsp.TEXT_DOCUMENT_REFERENCES)
    def references(ls: IcarusServer, params: lsp.ReferenceParams) -> list[lsp.Location]:
        name = name_at(ls, params.text_document.uri, params.position)
        if name is None:
            return []
        index = ls.analysis(params.text_document.uri).index
        tokens = index.definitions(name) if params.context.include_declaration else []
        return locations(ls, params.text_document.uri, tokens + index.references(name))

    @server.feature(lsp.TEXT_DOCUMENT_COMPLETION, lsp.CompletionOptions(trigger_characters=[":", "?"]))
    def complete(ls: IcarusServer, params: lsp.CompletionParams) -> lsp.CompletionList:
        analysis = ls.analysis(params.text_document.uri)
        line, character = ls.cursor(analysis, params.position)
        items = []
        for item in completions(analysis, ls.vocabulary, line, character):
            # The edit replaces the whole typed prefix: an editor that splits words at '-' would
            # otherwise keep "time-to-" in front of a completed time-to-impact.
            edit = lsp.TextEdit(range=lsp.Range(ls.position(analysis, line, item.start), params.position), new_text=item.label)
            documentation = markdown(item.doc) if item.doc else None
            items.append(lsp.CompletionItem(item.label, kind=COMPLETION_KIND[item.kind], detail=item.detail,
                                            documentation=documentation, text_edit=edit))
        return lsp.CompletionList(is_incomplete=False, items=items)

    @server.feature(lsp.TEXT_DOCUMENT_DOCUMENT_SYMBOL)
    def outline(ls: IcarusServer, params: lsp.DocumentSymbolParams) -> list[lsp.DocumentSymbol]:
        analysis = ls.analysis(params.text_document.uri)
        symbols = []
        for plan in analysis.index.plans:
            whole = lsp.Range(ls.position(analysis, plan.name.line, plan.name.start),
                              ls.position(analysis, plan.end_line, plan.end_character))
            symbols.append(lsp.DocumentSymbol(name=plan.name.text, kind=lsp.SymbolKind.Function, range=whole,
                                              selection_range=ls.token_range(analysis, plan.name),
                                              detail=f"({', '.join(plan.params)})"))
        return symbols

    return server
