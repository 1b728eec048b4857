#!/bin/sh
# Builds the no_std link check of the core (fails if std sneaks into flatloops).
exec cargo build --manifest-path "$(dirname "$0")/nostd/Cargo.toml" "$@"
