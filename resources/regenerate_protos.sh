#!/usr/bin/env bash
# Regenerates resources/*_pb2.py from resources/*.proto with a pinned generator.
# The generated modules are committed; run this only after changing a .proto file.
set -euo pipefail
cd "$(dirname "$0")"
venv=$(mktemp -d)
python3 -m venv "$venv"
"$venv/bin/pip" install -q "grpcio-tools==1.86.0"
"$venv/bin/python" -m grpc_tools.protoc -I . --python_out=. ssl_vision.proto ssl_referee.proto \
  ssl_tracker.proto ssl_envelope.proto ssl_vision_legacy.proto
# the legacy schema imports the 2014 one: from the package, not as a top-level module
sed -i 's/^import ssl_vision_pb2 as ssl__vision__pb2$/from camplan.resources import ssl_vision_pb2 as ssl__vision__pb2/' \
  ssl_vision_legacy_pb2.py
rm -rf "$venv"
echo "regenerated: $(ls ./*_pb2.py | tr '\n' ' ')"
