"""``python -m policies.model_io export PATH``: write the safe export of a trusted SB3 zip (`main`)."""

from policies.model_io.export import main

if __name__ == "__main__":
    raise SystemExit(main())
