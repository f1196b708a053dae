"""The running service: the FastAPI application (``app``), the web UI it serves (``web_ui``), where ``dogbo serve``
listens and the links it prints (``addresses``), and the demo study on the stand-in robot (``demo``)."""
