// Placeholder until the VO lands (issue 3).
