from graspsmith.cli.main import main

raise SystemExit(main())
