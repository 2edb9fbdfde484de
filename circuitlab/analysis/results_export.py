"""The export vocabulary every result object shares: ``to_csv``, ``to_dataframe``, ``to_dict``.

A result describes itself once as a table of named, equally long columns; CSV text (written
atomically by :mod:`circuitlab.io.files`, never onto an input file) and a pandas DataFrame are
both built from that table, so they hold the same numbers.  :func:`plain` turns numpy values
into the plain Python data that :func:`json.dumps` accepts; :func:`json_safe` also writes
non-finite numbers as None (strict JSON).  :func:`exact_csv_text` writes short tables with
text columns and numbers that read back bit for bit.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from circuitlab.errors import AnalysisError

__all__ = ["csv_text", "exact_csv_text", "write_csv", "dataframe", "plain", "json_safe"]


def csv_text(columns: Mapping[str, Any]) -> str:
    """CSV text of ``columns`` (name -> 1-D array, all of one length), ``%.10g`` numbers.

    Complex columns are refused: a result splits them into real columns
    (``mag_db``/``phase_deg``, ``re``/``im``) before it gets here.

    Parameters
    ----------
    columns
        Column name -> 1-D real array, in output order.

    Returns
    -------
    str
        A header line, then one line per row.

    Raises
    ------
    AnalysisError
        For a complex column, or columns that are not 1-D and of one length.

    Examples
    --------
    >>> print(csv_text({"f": np.array([1.0, 10.0]), "v": np.array([0.5, 1 / 3])}), end="")
    f,v
    1,0.5
    10,0.3333333333
    """
    from circuitlab.analysis.csv_format import format_columns

    arrays = [np.asarray(values) for values in columns.values()]
    if any(np.iscomplexobj(values) for values in arrays):
        raise AnalysisError("a CSV column is complex: split it into real columns first")
    lengths = {values.shape for values in arrays}
    if len(lengths) > 1 or any(values.ndim != 1 for values in arrays):
        raise AnalysisError("CSV columns must be one-dimensional and of one length; index the batch first")
    table = np.column_stack([values.astype(float) for values in arrays]) if arrays else np.zeros((0, 0))
    return ",".join(columns) + "\n" + (format_columns(table) if table.size else "")


def exact_csv_text(columns: Mapping[str, Any]) -> str:
    """CSV text of ``columns`` whose numbers read back exactly: text, integer and float columns.

    Floats are written in their shortest round-trip form (``repr``; ``NaN``, ``inf``), None as an
    empty field, text quoted where CSV needs it; meant for tables of a few thousand rows.

    Parameters
    ----------
    columns
        Column name -> sequence (all of one length), in output order.

    Examples
    --------
    >>> print(exact_csv_text({"element": ["R1", "C1"], "s": [1 / 3, float("nan")]}), end="")
    element,s
    R1,0.3333333333333333
    C1,NaN
    """
    import csv
    import io

    lists = [list(np.asarray(values).tolist()) if isinstance(values, np.ndarray) else list(values)
             for values in columns.values()]
    if len({len(values) for values in lists}) > 1:
        raise AnalysisError("CSV columns must be of one length")
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(list(columns))
    writer.writerows(zip(*(map(_exact_field, values) for values in lists)))
    return buffer.getvalue()


def _exact_field(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, (bool, np.bool_)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        return "NaN" if math.isnan(value) else repr(float(value))
    return str(value)


def write_csv(text: str, path: str | os.PathLike[str] | None,
              inputs: Iterable[str | os.PathLike[str]] = ()) -> str:
    """Write ``text`` to ``path`` atomically (refusing to overwrite an input) and return it.

    Parameters
    ----------
    text, path, inputs
        The content; where to write it (None: nowhere); the files read, which ``path`` must not be.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "out.csv"
    >>> write_csv("x,y\\n1,2\\n", path) == path.read_text()
    True
    >>> write_csv("x\\n", path, inputs=[path])
    Traceback (most recent call last):
    circuitlab.errors.CircuitlabError: ...out.csv: refusing to overwrite the input file ...out.csv; choose another output path
    """
    if path is not None:
        from circuitlab.io.files import atomic_write_text

        atomic_write_text(path, text, inputs=list(inputs))
    return text


def dataframe(columns: Mapping[str, Any]) -> Any:
    """A :class:`pandas.DataFrame` of ``columns``; a one-line :class:`AnalysisError` without pandas.

    Parameters
    ----------
    columns
        Column name -> array-like, in column order.

    Examples
    --------
    >>> import importlib.util
    >>> importlib.util.find_spec("pandas") is None or dataframe({"freq_hz": [1.0, 10.0]}).shape == (2, 1)
    True
    """
    try:
        import pandas
    except ImportError:
        raise AnalysisError("to_dataframe() needs pandas, which is not installed "
                            "(pip install pandas); to_csv() and to_dict() need nothing more") from None
    return pandas.DataFrame({name: np.asarray(values) for name, values in columns.items()})


def plain(value: Any) -> Any:
    """``value`` as plain JSON-able Python data.

    numpy arrays become (nested) lists, numpy scalars Python numbers, complex
    numbers ``{"re": ..., "im": ...}`` pairs (arrays of them a pair of lists),
    mappings dicts with string keys, tuples lists.  Non-finite floats stay
    floats (``json.dumps`` writes them as ``NaN``/``Infinity``).

    Parameters
    ----------
    value
        Nested mappings, sequences, numpy arrays and scalars.

    Returns
    -------
    Any
        The same data as dicts, lists, numbers, strings and None.

    Raises
    ------
    AnalysisError
        For any other type.

    Examples
    --------
    >>> plain({"v": np.array([1 + 2j]), "t": (np.float64(1.5), None)})
    {'v': {'re': [1.0], 'im': [2.0]}, 't': [1.5, None]}
    """
    if isinstance(value, Mapping):
        return {str(key): plain(item) for key, item in value.items()}
    if isinstance(value, np.ndarray):
        if np.iscomplexobj(value):
            return {"re": value.real.tolist(), "im": value.imag.tolist()}
        return value.tolist()
    if isinstance(value, (list, tuple)):
        return [plain(item) for item in value]
    if isinstance(value, (complex, np.complexfloating)):
        return {"re": float(value.real), "im": float(value.imag)}
    if isinstance(value, np.generic):
        return value.item()
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    raise AnalysisError(f"cannot export a {type(value).__name__} as plain data")


def json_safe(value: Any) -> Any:
    """:func:`plain` data with every non-finite float as None, which strict JSON accepts.

    Parameters
    ----------
    value
        What :func:`plain` accepts.

    Examples
    --------
    >>> json_safe({"std": float("nan"), "v": np.array([1.0, np.inf])})
    {'std': None, 'v': [1.0, None]}
    """
    return _finite_only(plain(value))


def _finite_only(value: Any) -> Any:
    if isinstance(value, dict):
        return {key: _finite_only(item) for key, item in value.items()}
    if isinstance(value, list):
        return [_finite_only(item) for item in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
