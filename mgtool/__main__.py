try:
    from .cli import main
except KeyboardInterrupt:  # Ctrl-C while the command line is being imported: one line, no traceback
    import sys
    sys.stderr.write("mgtool: interrupted (Ctrl-C)\n")
    raise SystemExit(130) from None

raise SystemExit(main())
