# Sourced by the checks (not a check itself: scripts/test runs only *.sh). Sets REPO, TARGET,
# SOFTSHADOW and PY where the caller has not (scripts/test sets them), so a check also runs alone
# once scripts/test has built the binary and the venv, and works from the repository.

REPO=${REPO:-$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)}
cd "$REPO"
TARGET=${CARGO_TARGET_DIR:-$REPO/target}
SOFTSHADOW=${SOFTSHADOW:-$TARGET/release/softshadow}
PY=${PY:-$REPO/.venv/bin/python}

# A check that is skipped in CI proves nothing: when CI is set (as CI services set it), a part
# of a check that would be skipped fails the check instead. Run by hand, it says what it skipped.
skip() {
  echo "$1"
  case ${CI:-} in
    "" | false | 0) ;;
    *) echo "${0##*/}: CI is set, so this skip is a failure"; exit 1 ;;
  esac
}

# Build the developer tools binary (src/bin/softshadow-dev) and print its path.
dev_tool() {
  # `|| return`: errexit does not reach into the command substitution that calls this.
  cargo build --release --quiet --features testkit --bin softshadow-dev >&2 || return 1
  echo "$TARGET/release/softshadow-dev"
}

# A scratch folder for the check's files, removed when the check exits: sets `work`.
scratch() {
  work=$(mktemp -d)
  trap 'rm -rf "$work"' EXIT
}

# The folder under target/checks/ where a check keeps its figures and pictures for a person to
# look at afterwards, emptied first: sets `keep`.
kept() {
  keep="$REPO/target/checks/$1"
  rm -rf "$keep"
  mkdir -p "$keep"
}
