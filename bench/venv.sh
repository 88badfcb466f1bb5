# Sourced by the bench scripts: makes (or reuses) the Python of target/bench-venv with the pinned
# packages of bench/requirements.txt and sets PY to it. Needs ROOT (the repository root).
VENV=$ROOT/target/bench-venv
# Reinstall only when requirements.txt changed since the last install.
STAMP=$VENV/.requirements.txt
if ! cmp -s "$ROOT/bench/requirements.txt" "$STAMP"; then
    echo "== python: installing bench/requirements.txt into $VENV" >&2
    python3 -m venv "$VENV"
    "$VENV/bin/pip" install --quiet -r "$ROOT/bench/requirements.txt"
    cp "$ROOT/bench/requirements.txt" "$STAMP"
fi
PY=$VENV/bin/python
