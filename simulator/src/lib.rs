//! Building thermal simulator and the SQL bridge it speaks.
