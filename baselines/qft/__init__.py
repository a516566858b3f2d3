"""The chapter's Quantitative Feedback Theory design method (section 2) as a toolkit."""
