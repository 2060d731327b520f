// Placeholder until densify lands (issue 4).
