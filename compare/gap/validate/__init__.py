"""The diagnosis checked where the answer is known: blind synthetic twins of every effect, and real lab records
whose answer it is not told."""
