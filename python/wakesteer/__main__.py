"""`python -m wakesteer`: what this installation uses (version, binaries, libwake, messages)."""
import json

from wakesteer import __version__
from wakesteer.common import paths

print(json.dumps({"version": __version__, **paths.describe()}, indent=1))
