"""VDA 5050 2.0.0: one module per message; where 2.0 and 2.1 agree the models are 2.1's."""

VERSION = "2.0.0"
MAJOR = "v2"
