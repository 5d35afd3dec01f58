"""openpi's websocket policy protocol: msgpack-numpy framing, a bounded client and a scripted server."""
