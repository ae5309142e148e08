#!/usr/bin/env bash
# Print the path of a Python interpreter of version $1 (e.g. 3.13): on PATH, else from pyenv.
set -euo pipefail
want="$1"
if command -v "python$want" >/dev/null 2>&1 && "python$want" -c "" >/dev/null 2>&1; then
  "python$want" -c "import sys; print(sys.executable)"; exit 0
fi
root=$(pyenv root 2>/dev/null || echo "$HOME/.pyenv")
for p in $(ls -d "$root"/versions/"$want"* 2>/dev/null | sort -V -r); do
  if [ -x "$p/bin/python" ]; then echo "$p/bin/python"; exit 0; fi
done
echo "error: no Python $want found (install it, or put python$want on PATH)" >&2
exit 1
