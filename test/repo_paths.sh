#!/usr/bin/env bash
# Nothing in the repository refers to a path outside it (issue 24): no tracked file names the
# workspace's folders (../shared/, /work/, /root/) that a clone does not have.
# usage: repo_paths.sh SOURCE_DIR
set -euo pipefail
cd "$1"
pattern='\.\./shared/|/work/|/root/'
if ! git rev-parse --git-dir > /dev/null 2>&1; then
  echo "repo_paths: not a git checkout; skipped"; exit 0
fi
hits=$(git ls-files -z | grep -zv '^test/repo_paths.sh$' | xargs -0 grep -nE "$pattern" -- 2>/dev/null || true)
if [ -n "$hits" ]; then
  echo "repo_paths: tracked files refer to paths outside the repository:"
  echo "$hits"
  exit 1
fi
echo "repo_paths: $(git ls-files | wc -l) tracked files, none refers to a path outside the repository"
