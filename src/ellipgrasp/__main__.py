from ellipgrasp.cli import main

raise SystemExit(main())
