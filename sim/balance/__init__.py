"""Balance feedback between the gait engine and the world (issue 12): estimate, detect, react."""
