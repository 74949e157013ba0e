"""prompts: versioned prompt templates and the small loader that fills them.

Templates are text files ``templates/<name>@<version>.txt`` with a ``[system]`` and a ``[user]``
section and ``$variables`` (`string.Template`). A changed prompt gets a new version; the rendered
prompt carries ``name@version``, which enters every LLM cache key. Imports nothing else of ours.
"""

from prompts.templates_io import Prompt, Template, format_objects, load, names, pluralize, render

__all__ = ["Prompt", "Template", "format_objects", "load", "names", "pluralize", "render"]
