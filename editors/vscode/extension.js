// Starts `icarus lsp` (the command in the setting icarus.server.command) for .icarus files.
const vscode = require("vscode");
const { LanguageClient } = require("vscode-languageclient/node");

let client;

function activate(context) {
  const [command, ...args] = vscode.workspace.getConfiguration("icarus").get("server.command");
  const server = { command, args };
  client = new LanguageClient("icarus", "Icarus language server", { run: server, debug: server }, {
    documentSelector: [{ language: "icarus" }],
  });
  client.start();
  context.subscriptions.push({ dispose: () => client && client.stop() });
}

function deactivate() {
  return client ? client.stop() : undefined;
}

module.exports = { activate, deactivate };
