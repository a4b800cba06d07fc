"""The interactive REPL (`rclang repl`), composed from prompt_toolkit's parts: the prompt
(`prompt.py`), the completer (`complete.py`), the foreground job with its Ctrl-C and progress bar
(`jobs.py`), the `:` helpers (`helpers.py`), their texts (`describe.py`) and the loop (`app.py`),
over a session as `protocol.py` declares it.

This package is the only one that imports prompt_toolkit and pygments; nothing imports it but the
`repl` command, when it runs.
"""
