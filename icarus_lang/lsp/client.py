"""A scripted client of ``icarus lsp``: pygls's own client starts the command and talks to it over stdio,
as an editor does. The tests drive the server through it, and so does editors/session_picture.py."""

from __future__ import annotations

import asyncio
import sys
from collections.abc import Awaitable, Callable

from lsprotocol import types as lsp
from pygls.lsp.client import BaseLanguageClient

TIMEOUT = 120  # seconds for any one answer: generous, a loaded machine starts Python slowly


class Client(BaseLanguageClient):
    """Keeps every published diagnostic list by document version, so a script can wait for one."""

    def __init__(self):
        super().__init__("icarus-script", "1")
        self.published: dict[int | None, list[lsp.Diagnostic]] = {}
        self.arrived = asyncio.Event()

        @self.feature(lsp.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS)
        def diagnostics(params: lsp.PublishDiagnosticsParams) -> None:
            self.published[params.version] = list(params.diagnostics)
            self.arrived.set()

    async def diagnostics_of(self, version: int) -> list[lsp.Diagnostic]:
        """The diagnostics the server published for ``version`` of the document, once they arrive."""
        async def wait():
            while version not in self.published:
                self.arrived.clear()
                await self.arrived.wait()
            return self.published[version]
        return await asyncio.wait_for(wait(), TIMEOUT)

    async def ask(self, request: Callable[..., Awaitable], params):
        """A request's answer, or TimeoutError after TIMEOUT seconds."""
        return await asyncio.wait_for(request(params), TIMEOUT)


async def session(server_args: list[str], script: Callable[[Client, dict], Awaitable[None]], cwd: str) -> dict:
    """Start ``python -m icarus_lang lsp *server_args``, initialise, run ``script(client, results)``, shut down;
    the results dict (with the initialize answer under "initialize") is returned."""
    client = Client()
    await client.start_io(sys.executable, "-m", "icarus_lang", "lsp", *server_args, cwd=cwd)
    try:
        results = {"initialize": await client.ask(client.initialize_async, lsp.InitializeParams(
            capabilities=lsp.ClientCapabilities(), root_uri=None))}
        client.initialized(lsp.InitializedParams())
        await script(client, results)
        await client.ask(client.shutdown_async, None)
        client.exit(None)
        await asyncio.wait_for(client.stop(), TIMEOUT)
        return results
    finally:
        server = client._server  # pygls keeps the process private; a script that failed must not leave it
        if server is not None and server.returncode is None:
            server.kill()
