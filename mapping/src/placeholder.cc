// Placeholder until mapping lands (issue 5).
