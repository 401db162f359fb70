"""The live monitoring GUI (the paper's Fig. 7): a web page that shows the floor and every AGV
live and lets an operator act, served with a REST API and a WebSocket stream.

``view`` turns the twin into what the page shows (pure functions), ``live`` runs the twin in
step with the wall clock, ``replay`` plays a recorded history back, ``server`` is the FastAPI
app, ``video`` turns a recorded run into a video; ``static/`` holds the page itself (HTML,
CSS and JavaScript, no build step).
"""
