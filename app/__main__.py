"""``python -m app``: start the teaching app (same as ``sdsrm-app``)."""

from app.teaching.main import main

if __name__ == "__main__":
    raise SystemExit(main())
