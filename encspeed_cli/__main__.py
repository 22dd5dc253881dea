from encspeed_cli.cli import main

main()
