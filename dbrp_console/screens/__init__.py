"""The console's screens, one per stage of the workflow, plus help and dialogs."""
