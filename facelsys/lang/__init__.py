"""The language's neutral definitions, below the compiler and the runtime: the IR (`ir`), what
expressions mean (`semantics`), the parameter and role specs operators and schemes declare
(`specs`), and what the compiler is told of them (`catalogue`)."""
