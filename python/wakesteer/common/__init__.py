"""The bottom layer: where the built parts are (paths), angle wrapping (angles), the JSON lines and
provenance every tool prints (jsonreport). Imports nothing of wakesteer."""
