import sys

try:
    from lava_proprio.cli import main
except KeyboardInterrupt:  # Ctrl-C while the package loads: one line, like anywhere else
    print("lava-proprio: interrupted", file=sys.stderr)
    sys.exit(130)

sys.exit(main())
