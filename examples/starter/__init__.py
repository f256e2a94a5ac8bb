"""The starter folder that ``pathbench init DIR`` writes (this file excepted): a plugin
tracker, a campaign that runs it against built-in trackers, and the plugin's test. Shipped
inside the package as ``pathbench.example_files``."""
