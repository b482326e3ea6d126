"""``icarus lsp``: the language server on stdin and stdout, for an editor to start."""

from __future__ import annotations

from icarus_lang.world import Vocabulary

from .app import abort, main
from .plans import vocabulary, vocabulary_option, world_option


@main.command(short_help="Serve the Icarus language server on stdin/stdout (for editors).")
@world_option
@vocabulary_option
def lsp(world: str, vocabulary_file: str | None) -> None:
    """Speak the Language Server Protocol on stdin and stdout: an editor starts this command and shows
    the checker's diagnostics as you type, hovers, go to definition, references, completion and the outline.

    Needs the optional packages pygls and lsprotocol: pip install 'icarus-lang[lsp]'.
    """
    try:
        from icarus_lang.lsp.server import make_server
    except ImportError as error:
        abort(f"icarus lsp needs the optional packages pygls and lsprotocol ({error.name or error} is missing): "
              "pip install 'icarus-lang[lsp]'")
    make_server(vocabulary(world, vocabulary_file) or Vocabulary()).start_io()
