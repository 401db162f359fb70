"""VDA 5050 2.1.0: one module per message."""

VERSION = "2.1.0"
MAJOR = "v2"
