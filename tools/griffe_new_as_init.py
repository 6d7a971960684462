"""griffe extension: a class whose stub declares ``__new__`` (an extension type: its constructor
is ``__new__``, it has no ``__init__``) is documented with that signature, as if it were an
``__init__``, so that mkdocstrings' ``merge_init_into_class`` shows the constructor's parameters,
types and defaults in the class's signature and its "Args" table."""

from __future__ import annotations

from typing import Any

import griffe


class NewAsInit(griffe.Extension):
    def on_class_members(self, *, cls: griffe.Class, **kwargs: Any) -> None:
        new = cls.members.get("__new__")
        if "__init__" in cls.members or not isinstance(new, griffe.Function):
            return
        params = list(new.parameters)
        if params and params[0].name == "cls":
            params[0] = griffe.Parameter("self", annotation=None, kind=params[0].kind, default=None)
        init = griffe.Function(
            "__init__",
            parameters=griffe.Parameters(*params),
            returns="None",
            lineno=new.lineno,
            endlineno=new.endlineno,
            parent=cls,
        )
        cls.set_member("__init__", init)
