"""prompts: versioned prompt templates and their loader.

Built by issue 3 ("LLM port, mocks, and room polling"); imports nothing else of this project.
"""
