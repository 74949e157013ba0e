"""The LLM port: a small protocol, its request and response types, and the real HTTP client."""

from sg_pipeline.llm.port import LLM, ChatRequest, ChatResponse, Message, Usage

__all__ = ["LLM", "ChatRequest", "ChatResponse", "Message", "Usage"]
