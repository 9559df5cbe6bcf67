"""The planning service: JSON-RPC 2.0 over ZeroMQ (`protocol`), its methods (`service`), the server loop
(`server`) and a Python client (`client`)."""
