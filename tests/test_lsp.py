"""``icarus lsp`` through a real client session: pygls's client starts ``python -m icarus_lang lsp`` and
speaks the protocol to it over stdio, as an editor does (no handler is called directly).

One session per vocabulary runs the whole script once (starting the server costs a second or more under
load); the tests below each read one part of its transcript.
"""

from __future__ import annotations

import asyncio
import sys
from pathlib import Path

import pytest

pytest.importorskip("pygls")
from lsprotocol import types as lsp  # noqa: E402

from icarus_lang.lsp.client import Client, session  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
DRIVE = (ROOT / "plans" / "drive.icarus").read_text()
URI = "file:///work/drive.icarus"
# Half a name typed into the last plan's :means: the file no longer parses.
head, cruise, tail = DRIVE.rpartition("  :means [ cruise() ]\n")
TYPING = head + "  :means [ time-to\n" + tail


def lines_of(text: str, needle: str) -> tuple[int, int]:
    """(0-based line, character) of the first ``needle`` in ``text``."""
    for number, line in enumerate(text.splitlines()):
        if needle in line:
            return number, line.index(needle)
    raise AssertionError(f"{needle!r} not in the text")


def at(line: int, character: int) -> dict:
    return {"text_document": lsp.TextDocumentIdentifier(URI), "position": lsp.Position(line, character)}


async def freeway_script(client: Client, results: dict) -> None:
    broken = DRIVE.replace("hard-brake()", "hard-brak()")
    client.text_document_did_open(lsp.DidOpenTextDocumentParams(lsp.TextDocumentItem(uri=URI, language_id="icarus", version=1, text=broken)))
    results["opened"] = await client.diagnostics_of(1)
    # The fix typed in as an editor sends it: an incremental change of the one character.
    line, character = lines_of(broken, "hard-brak()")
    end = lsp.Position(line, character + len("hard-brak"))
    client.text_document_did_change(lsp.DidChangeTextDocumentParams(
        lsp.VersionedTextDocumentIdentifier(uri=URI, version=2), [lsp.TextDocumentContentChangePartial(lsp.Range(end, end), "e")]))
    results["fixed"] = await client.diagnostics_of(2)

    hover_at = {name: lines_of(DRIVE, name) for name in
                ("time-to-impact()", "Too-close()", "abs(?rt)", "change-left()", ":means [ hard-brake")}
    results["hover"] = {name: await client.ask(client.text_document_hover_async, lsp.HoverParams(**at(*where)))
                        for name, where in hover_at.items()}
    results["definition"] = await client.ask(client.text_document_definition_async,
                                      lsp.DefinitionParams(**at(*lines_of(DRIVE, "move-left (?art)"))))
    results["references"] = await client.ask(client.text_document_references_async, lsp.ReferenceParams(
        **at(*lines_of(DRIVE, "Too-close()")), context=lsp.ReferenceContext(include_declaration=True)))
    results["symbols"] = await client.ask(client.text_document_document_symbol_async,
                                   lsp.DocumentSymbolParams(lsp.TextDocumentIdentifier(URI)))
    client.text_document_did_change(lsp.DidChangeTextDocumentParams(
        lsp.VersionedTextDocumentIdentifier(uri=URI, version=3), [lsp.TextDocumentContentChangeWholeDocument(TYPING)]))
    results["typing"] = await client.diagnostics_of(3)
    typed = lines_of(TYPING, "[ time-to")
    results["completion"] = await client.ask(client.text_document_completion_async,
                                      lsp.CompletionParams(**at(typed[0], typed[1] + len("[ time-to"))))
    results["hover while broken"] = await client.ask(client.text_document_hover_async,
                                              lsp.HoverParams(**at(*lines_of(DRIVE, "Emergency-brake ()"))))


@pytest.fixture(scope="module")
def freeway() -> dict:
    return asyncio.run(session([], freeway_script, str(ROOT)))


def test_the_server_says_what_it_offers(freeway):
    capabilities = freeway["initialize"].capabilities
    assert freeway["initialize"].server_info.name == "icarus"
    assert capabilities.hover_provider and capabilities.definition_provider and capabilities.references_provider
    assert capabilities.document_symbol_provider
    assert set(capabilities.completion_provider.trigger_characters) == {":", "?"}


def test_diagnostics_on_open_are_the_checkers_with_range_and_hint(freeway):
    [diagnostic] = freeway["opened"]
    line, character = lines_of(DRIVE, "hard-brake()")
    assert diagnostic.range == lsp.Range(lsp.Position(line, character), lsp.Position(line, character + 9))
    assert diagnostic.severity == lsp.DiagnosticSeverity.Error
    assert diagnostic.message == "unknown plan or function hard-brak\nhint: did you mean hard-brake?"
    assert diagnostic.source == "icarus"


def test_an_incremental_edit_that_fixes_the_file_clears_its_diagnostics(freeway):
    assert freeway["fixed"] == []


def test_a_half_typed_name_is_the_parsers_error_at_the_end_of_the_file(freeway):
    [diagnostic] = freeway["typing"]
    assert diagnostic.severity == lsp.DiagnosticSeverity.Error
    assert diagnostic.message.startswith("unexpected end of the file")
    assert diagnostic.range.start.line == len(DRIVE.splitlines()) - 1


def hover_text(freeway, name: str) -> str:
    return freeway["hover"][name].contents.value


def test_hover_on_a_sensor_gives_kind_arity_units_and_its_description(freeway):
    text = hover_text(freeway, "time-to-impact()")
    assert text.startswith("**time-to-impact** sensor · 0 arguments · returns number · units: seconds")
    assert "seconds until the agent reaches the car ahead" in text
    line, character = lines_of(DRIVE, "time-to-impact()")
    assert freeway["hover"]["time-to-impact()"].range == lsp.Range(
        lsp.Position(line, character), lsp.Position(line, character + len("time-to-impact")))


def test_hover_on_a_plan_counts_its_callers_and_quotes_its_comment(freeway):
    text = hover_text(freeway, "Too-close()")
    line, _ = lines_of(DRIVE, "Too-close ()")
    assert text.startswith(f"**Too-close** plan · 0 parameters · line {line + 1} · called from 3 places")
    assert "Closer to the car ahead than one second of travel" in text


def test_hover_on_an_action_a_builtin_and_a_field(freeway):
    assert hover_text(freeway, "change-left()").startswith("**change-left** primitive action · 0 arguments")
    assert "start a lane change to the left" in hover_text(freeway, "change-left()")
    assert hover_text(freeway, "abs(?rt)").startswith("**abs** built-in function · 1 argument")
    assert "choice point" in hover_text(freeway, ":means [ hard-brake")


def test_hover_still_works_while_the_file_does_not_parse(freeway):
    assert freeway["hover while broken"].contents.value.startswith("**Emergency-brake** plan")


def test_definition_of_a_plan_is_its_head(freeway):
    [location] = freeway["definition"]
    line = next(number for number, text in enumerate(DRIVE.splitlines()) if text.startswith("move-left ("))
    assert line > lines_of(DRIVE, "move-left (?art)")[0]  # the request was at the call, above the head
    assert location.uri == URI
    assert location.range == lsp.Range(lsp.Position(line, 0), lsp.Position(line, len("move-left")))


def test_references_are_the_head_and_every_call(freeway):
    found = sorted((r.range.start.line, r.range.start.character) for r in freeway["references"])
    expected = sorted((number, line.index("Too-close")) for number, line in enumerate(DRIVE.splitlines())
                      if "Too-close" in line and not line.lstrip().startswith(";"))
    assert found == expected and len(found) == 4


def test_the_outline_lists_every_plan_in_order_with_its_parameters(freeway):
    symbols = freeway["symbols"]
    heads = [line.split(" (")[0] for line in DRIVE.splitlines() if line[:1].isalpha()]
    assert [s.name for s in symbols] == heads
    cruise = next(s for s in symbols if s.name == "safe-cruise")
    assert cruise.detail == "(?tti, ?rd, ?art)" and cruise.kind == lsp.SymbolKind.Function
    assert cruise.range.start.line < cruise.range.end.line


def test_completion_offers_plans_sensors_actions_and_replaces_the_whole_typed_name(freeway):
    items = {item.label: item for item in freeway["completion"].items}
    assert items["time-to-impact"].kind == lsp.CompletionItemKind.Variable
    assert items["Emergency-brake"].kind == lsp.CompletionItemKind.Function
    assert items["change-right"].kind == lsp.CompletionItemKind.Event
    assert "sqrt" in items and "bind" in items
    edit = items["time-to-impact"].text_edit
    assert edit.new_text == "time-to-impact"
    assert edit.range.end.character - edit.range.start.character == len("time-to")


async def vocabulary_script(client: Client, results: dict) -> None:
    text = "Warm ()\n  :objective [ temperature() > 20 ]\n  :means [ heat() cruise() ]\n"
    client.text_document_did_open(lsp.DidOpenTextDocumentParams(lsp.TextDocumentItem(uri=URI, language_id="icarus", version=1, text=text)))
    results["opened"] = await client.diagnostics_of(1)
    results["hover"] = await client.ask(client.text_document_hover_async,
                                        lsp.HoverParams(**at(1, text.splitlines()[1].index("temperature"))))
    assert text.splitlines()[2].startswith("  :m")
    results["fields"] = await client.ask(client.text_document_completion_async, lsp.CompletionParams(**at(2, 3)))


def test_a_vocabulary_file_replaces_the_freeway(tmp_path):
    vocabulary = tmp_path / "room.toml"
    vocabulary.write_text('[sensors]\ntemperature = { arity = 0, doc = "the room (degrees C)" }\n'
                          '[actions]\nheat = { doc = "turn the heater on" }\n')
    results = asyncio.run(session(["--vocabulary", str(vocabulary)], vocabulary_script, str(ROOT)))
    [unknown] = results["opened"]
    assert unknown.message.startswith("unknown plan or function cruise")  # a freeway action, not in this world
    assert results["hover"].contents.value == "**temperature** sensor · 0 arguments · returns number\n\nthe room (degrees C)"
    assert [item.label for item in results["fields"].items] == [":objective", ":requires", ":means"]


def test_without_pygls_the_command_names_the_extra(monkeypatch):
    from click.testing import CliRunner

    from icarus_lang.cli import main

    monkeypatch.setitem(sys.modules, "pygls", None)
    monkeypatch.setitem(sys.modules, "pygls.lsp.server", None)
    monkeypatch.delitem(sys.modules, "icarus_lang.lsp.server", raising=False)
    result = CliRunner().invoke(main, ["lsp"])
    assert result.exit_code == 1
    assert "pip install 'icarus-lang[lsp]'" in result.output and "Traceback" not in result.output


def test_columns_cross_into_the_clients_units():
    from icarus_lang.lsp.server import from_client, to_client

    line = 'bind (?s, "é😋") ?x'  # é is one UTF-16 unit and two UTF-8 bytes; 😋 two units and four bytes
    x = line.index("?x")
    assert to_client(line, x, lsp.PositionEncodingKind.Utf16) == x + 1
    assert to_client(line, x, lsp.PositionEncodingKind.Utf8) == x + 1 + 3
    assert to_client(line, x, lsp.PositionEncodingKind.Utf32) == x
    for encoding in (lsp.PositionEncodingKind.Utf8, lsp.PositionEncodingKind.Utf16, lsp.PositionEncodingKind.Utf32):
        assert [from_client(line, to_client(line, c, encoding), encoding) for c in range(len(line) + 1)] == \
            list(range(len(line) + 1))
