"""The Icarus language server (``icarus lsp``): diagnostics, hover, navigation and completion for editors.

``index`` finds names from the tokens, ``analysis`` says what to show, both
plain Python; only ``server`` needs the optional pygls and lsprotocol
(``pip install 'icarus-lang[lsp]'``).
"""
