"""Text of a sample: deterministic descriptions, faithfulness checks and the LLM client."""
