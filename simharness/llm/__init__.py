"""LLM backends by name, the mocks (oracle, prior, replay) and the OpenAI-compatible mock server."""
